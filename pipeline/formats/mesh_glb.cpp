#include "pipeline/formats/mesh_glb.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "sylva/version.h"

namespace sylva {

size_t Mesh::vertex_count() const {
  size_t n = 0;
  for (const auto& p : primitives) n += p.positions.size();
  return n;
}

size_t Mesh::triangle_count() const {
  size_t n = 0;
  for (const auto& p : primitives) n += p.indices.size() / 3;
  return n;
}

namespace {

tinygltf::Value to_value(const nlohmann::json& j) {
  switch (j.type()) {
    case nlohmann::json::value_t::object: {
      tinygltf::Value::Object o;
      for (auto it = j.begin(); it != j.end(); ++it) o[it.key()] = to_value(it.value());
      return tinygltf::Value(std::move(o));
    }
    case nlohmann::json::value_t::array: {
      tinygltf::Value::Array a;
      for (const auto& e : j) a.push_back(to_value(e));
      return tinygltf::Value(std::move(a));
    }
    case nlohmann::json::value_t::string: return tinygltf::Value(j.get<std::string>());
    case nlohmann::json::value_t::boolean: return tinygltf::Value(j.get<bool>());
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned: return tinygltf::Value(j.get<int>());
    case nlohmann::json::value_t::number_float: return tinygltf::Value(j.get<double>());
    default: return tinygltf::Value();
  }
}

nlohmann::json from_value(const tinygltf::Value& v) {
  if (v.IsObject()) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& k : v.Keys()) o[k] = from_value(v.Get(k));
    return o;
  }
  if (v.IsArray()) {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(from_value(v.Get(static_cast<int>(i))));
    return a;
  }
  if (v.IsString()) return v.Get<std::string>();
  if (v.IsBool()) return v.Get<bool>();
  if (v.IsInt()) return v.Get<int>();
  if (v.IsNumber()) return v.GetNumberAsDouble();
  return nullptr;
}

// Appends `bytes` to buffer 0 (4-byte aligned) as a new bufferView; returns its index.
int add_view(tinygltf::Model& m, const void* data, size_t bytes, int target) {
  auto& buf = m.buffers[0].data;
  while (buf.size() % 4) buf.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = buf.size();
  v.byteLength = bytes;
  v.target = target;
  buf.insert(buf.end(), static_cast<const unsigned char*>(data),
             static_cast<const unsigned char*>(data) + bytes);
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size() - 1);
}

template <class V>
int add_accessor(tinygltf::Model& m, const std::vector<V>& items, int type, bool bounds) {
  constexpr int comps = sizeof(V) / sizeof(float);
  tinygltf::Accessor a;
  a.bufferView = add_view(m, items.data(), items.size() * sizeof(V), TINYGLTF_TARGET_ARRAY_BUFFER);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.count = items.size();
  a.type = type;
  if (bounds && !items.empty()) {
    a.minValues.assign(comps, std::numeric_limits<double>::infinity());
    a.maxValues.assign(comps, -std::numeric_limits<double>::infinity());
    for (const auto& it : items)
      for (int c = 0; c < comps; ++c) {
        a.minValues[c] = std::min<double>(a.minValues[c], it[c]);
        a.maxValues[c] = std::max<double>(a.maxValues[c], it[c]);
      }
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size() - 1);
}

}  // namespace

std::string encode_mesh_glb(const Mesh& mesh) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.asset.generator = kGenerator;
  m.buffers.resize(1);
  std::map<std::string, int> material_index;
  tinygltf::Mesh gm;
  gm.name = mesh.name;
  for (const auto& p : mesh.primitives) {
    SYLVA_CHECK(p.normals.empty() || p.normals.size() == p.positions.size());
    SYLVA_CHECK(p.tangents.empty() || p.tangents.size() == p.positions.size());
    SYLVA_CHECK(p.uvs.empty() || p.uvs.size() == p.positions.size());
    SYLVA_CHECK_EQ(p.indices.size() % 3, 0u);
    if (p.positions.empty() || p.indices.empty()) continue;  // glTF forbids empty accessors
    auto [it, inserted] = material_index.try_emplace(p.material, static_cast<int>(m.materials.size()));
    if (inserted) {
      tinygltf::Material mat;
      mat.name = p.material;
      mat.doubleSided = p.double_sided;
      if (p.alpha_mask) {
        mat.alphaMode = "MASK";
        mat.alphaCutoff = 0.5;
      }
      mat.pbrMetallicRoughness.metallicFactor = 0.0;
      mat.pbrMetallicRoughness.roughnessFactor = 0.9;
      m.materials.push_back(mat);
    }
    tinygltf::Primitive gp;
    gp.mode = TINYGLTF_MODE_TRIANGLES;
    gp.material = it->second;
    gp.attributes["POSITION"] = add_accessor(m, p.positions, TINYGLTF_TYPE_VEC3, true);
    if (!p.normals.empty()) gp.attributes["NORMAL"] = add_accessor(m, p.normals, TINYGLTF_TYPE_VEC3, false);
    if (!p.tangents.empty()) gp.attributes["TANGENT"] = add_accessor(m, p.tangents, TINYGLTF_TYPE_VEC4, false);
    if (!p.uvs.empty()) gp.attributes["TEXCOORD_0"] = add_accessor(m, p.uvs, TINYGLTF_TYPE_VEC2, false);
    tinygltf::Accessor ia;
    ia.bufferView = add_view(m, p.indices.data(), p.indices.size() * 4,
                             TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    ia.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    ia.count = p.indices.size();
    ia.type = TINYGLTF_TYPE_SCALAR;
    m.accessors.push_back(ia);
    gp.indices = static_cast<int>(m.accessors.size() - 1);
    gm.primitives.push_back(gp);
  }
  if (!mesh.extras.empty()) gm.extras = to_value(mesh.extras);
  tinygltf::Scene scene;
  if (!gm.primitives.empty()) {
    m.meshes.push_back(gm);
    tinygltf::Node node;
    node.mesh = 0;
    node.name = mesh.name;
    m.nodes.push_back(node);
    scene.nodes.push_back(0);
  } else if (!mesh.extras.empty()) {
    scene.extras = to_value(mesh.extras);  // keep metadata of an empty mesh
  } else {
    scene.name = mesh.name.empty() ? "empty" : mesh.name;  // an empty scene is written as null
  }
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  if (m.buffers[0].data.empty()) m.buffers.clear();
  std::ostringstream out;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&m, out, false, true))
    throw InternalError("tinygltf failed to encode mesh '" + mesh.name + "'");
  return out.str();
}

namespace {

template <class V>
void read_accessor(const tinygltf::Model& m, int index, int type, std::vector<V>& out,
                   const std::string& name) {
  auto fail = [&](const std::string& w) { throw InputError(SourceLoc{name, 0, 0}, w); };
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) fail("accessor index out of range");
  const auto& a = m.accessors[static_cast<size_t>(index)];
  if (a.type != type || a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
    fail("accessor " + std::to_string(index) + " is not float of the expected type (lossless meshes only)");
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size())) fail("bad bufferView");
  const auto& v = m.bufferViews[static_cast<size_t>(a.bufferView)];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size())) fail("bufferView names no buffer");
  const auto& b = m.buffers[static_cast<size_t>(v.buffer)].data;
  size_t stride = v.byteStride ? v.byteStride : sizeof(V);
  size_t start = v.byteOffset + a.byteOffset;
  if (a.count && start + (a.count - 1) * stride + sizeof(V) > b.size()) fail("accessor exceeds its buffer");
  out.resize(a.count);
  for (size_t i = 0; i < a.count; ++i) std::memcpy(&out[i], b.data() + start + i * stride, sizeof(V));
}

}  // namespace

Mesh decode_mesh_glb(std::string_view bytes, const std::string& name) {
  tinygltf::Model m;
  tinygltf::TinyGLTF loader;
  // A mesh file is self-contained (its buffer is the GLB's BIN chunk): a buffer or image URI
  // naming another file is refused instead of followed (it could name anything on disk).
  tinygltf::FsCallbacks no_files{};
  no_files.FileExists = [](const std::string&, void*) { return false; };
  no_files.ExpandFilePath = [](const std::string& p, void*) { return p; };
  no_files.ReadWholeFile = [](std::vector<unsigned char>*, std::string* why, const std::string& p, void*) {
    if (why) *why += "refers to the external file '" + p + "' (mesh files are self-contained)";
    return false;
  };
  no_files.WriteWholeFile = [](std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
    return false;
  };
  loader.SetFsCallbacks(no_files);
  std::string err, warn;
  if (!loader.LoadBinaryFromMemory(&m, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                   static_cast<unsigned>(bytes.size())))
    throw InputError(SourceLoc{name, 0, 0}, "not a readable glTF binary: " + err);
  Mesh mesh;
  if (!m.scenes.empty()) mesh.extras = from_value(m.scenes[0].extras);
  if (mesh.extras.is_null()) mesh.extras = nlohmann::json::object();
  if (m.meshes.empty()) return mesh;
  const auto& gm = m.meshes[0];
  mesh.name = gm.name;
  if (gm.extras.IsObject()) mesh.extras = from_value(gm.extras);
  for (const auto& gp : gm.primitives) {
    MeshPrimitive p;
    if (gp.material >= 0 && gp.material < static_cast<int>(m.materials.size())) {
      const auto& mat = m.materials[static_cast<size_t>(gp.material)];
      p.material = mat.name;
      p.double_sided = mat.doubleSided;
      p.alpha_mask = mat.alphaMode == "MASK";
    }
    auto attr = [&](const char* k) {
      auto it = gp.attributes.find(k);
      return it == gp.attributes.end() ? -1 : it->second;
    };
    read_accessor(m, attr("POSITION"), TINYGLTF_TYPE_VEC3, p.positions, name);
    if (attr("NORMAL") >= 0) read_accessor(m, attr("NORMAL"), TINYGLTF_TYPE_VEC3, p.normals, name);
    if (attr("TANGENT") >= 0) read_accessor(m, attr("TANGENT"), TINYGLTF_TYPE_VEC4, p.tangents, name);
    if (attr("TEXCOORD_0") >= 0) read_accessor(m, attr("TEXCOORD_0"), TINYGLTF_TYPE_VEC2, p.uvs, name);
    if (gp.indices < 0) throw InputError(SourceLoc{name, 0, 0}, "primitive without indices");
    auto bad_indices = [&](const char* what) { throw InputError(SourceLoc{name, 0, 0}, what); };
    if (gp.indices >= static_cast<int>(m.accessors.size())) bad_indices("indices accessor out of range");
    const auto& ia = m.accessors[static_cast<size_t>(gp.indices)];
    if (ia.bufferView < 0 || ia.bufferView >= static_cast<int>(m.bufferViews.size()))
      bad_indices("indices bufferView out of range");
    const auto& iv = m.bufferViews[static_cast<size_t>(ia.bufferView)];
    if (iv.buffer < 0 || iv.buffer >= static_cast<int>(m.buffers.size())) bad_indices("indices bufferView names no buffer");
    const auto& ib = m.buffers[static_cast<size_t>(iv.buffer)].data;
    if (ia.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT ||
        iv.byteOffset + ia.byteOffset + ia.count * 4 > ib.size())
      throw InputError(SourceLoc{name, 0, 0}, "indices must be uint32 inside their buffer");
    p.indices.resize(ia.count);
    if (ia.count) std::memcpy(p.indices.data(), ib.data() + iv.byteOffset + ia.byteOffset, ia.count * 4);
    for (uint32_t i : p.indices)
      if (i >= p.positions.size()) throw InputError(SourceLoc{name, 0, 0}, "index out of range");
    if (auto n = p.positions.size(); (!p.normals.empty() && p.normals.size() != n) ||
                                     (!p.tangents.empty() && p.tangents.size() != n) ||
                                     (!p.uvs.empty() && p.uvs.size() != n) || p.indices.size() % 3)
      throw InputError(SourceLoc{name, 0, 0}, "attribute counts differ from POSITION's, or the "
                                              "indices are not whole triangles");
    mesh.primitives.push_back(std::move(p));
  }
  return mesh;
}

void write_mesh_glb(const std::filesystem::path& path, const Mesh& mesh) {
  write_file_atomic(path, encode_mesh_glb(mesh));
}

Mesh read_mesh_glb(const std::filesystem::path& path) {
  return decode_mesh_glb(read_file(path), path.string());
}

}  // namespace sylva
