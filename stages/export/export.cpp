#include "stages/export/export.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <span>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/mesh_quantize.h"
#include "sylva/version.h"
#include "stages/export/codecs.h"

namespace sylva::exporter {
namespace {

// A per-tile file beside forest.glb (the tileset's URIs).
std::string tile_file(int level, int x, int y) { return dataset::export_tile_name(level, x, y); }

using json = nlohmann::json;

constexpr int kFloat = 5126, kUint = 5125, kUshort = 5123, kShort = 5122, kByte = 5120;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963;

enum class Codec { kNone, kDraco, kMeshopt };

Codec codec_of(const ExportParams& p) {
  if (p.compression == "draco") return Codec::kDraco;
  if (p.compression == "meshopt") return Codec::kMeshopt;
  return Codec::kNone;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// ---- quantisation of compression meshopt (KHR_mesh_quantization) ----------------------
// Grids are powers of two with origin 0 (pipeline/formats/mesh_quantize.h), the grids of
// the mesh files themselves, so that the default grids store a dataset's positions and
// uvs exactly ("quantise once"); only normals (and tangents) are re-quantised, to fewer
// octahedral bits.

// POSITION of one mesh: p = 2^e·(q + o), q uint16, one uniform scale so that normals need
// no correction; the transform sits on the mesh's node, or is folded into the instance
// transforms of an instanced node (which EXT_mesh_gpu_instancing applies before the
// node's own): T' = T + R·(S ⊙ 2^e·o), S' = S·2^e.
struct PositionGrid {
  int e = 0;
  std::array<int64_t, 3> o{};
  double scale() const { return std::ldexp(1.0, e); }
  glm::dvec3 offset() const {
    return {std::ldexp(static_cast<double>(o[0]), e), std::ldexp(static_cast<double>(o[1]), e),
            std::ldexp(static_cast<double>(o[2]), e)};
  }
};

// TEXCOORD_0 of the primitives of one material: u = 2^e·(q + o) per axis, q uint16, in the
// material's KHR_texture_transform (offset 2^e·o, scale 2^e).
struct UvGrid {
  std::array<int, 2> e{};
  std::array<int64_t, 2> o{};
  auto operator<=>(const UvGrid&) const = default;
};

bool drawable(const MeshPrimitive& p) { return !p.positions.empty() && p.indices.size() >= 3; }

// The finest grid 2^e, e ≥ min_exponent, on which every position of `meshes` spans at
// most 65535 steps (the meshes share it: the LODs of one model share instance streams).
PositionGrid position_grid(std::span<const Mesh* const> meshes, int min_exponent) {
  std::array<quant::Range, 3> r;
  for (const Mesh* m : meshes)
    for (const MeshPrimitive& p : m->primitives)
      if (drawable(p))
        for (const glm::vec3& v : p.positions)
          for (int c = 0; c < 3; ++c) r[static_cast<size_t>(c)].add(v[c]);
  PositionGrid g;
  g.e = std::max(quant::finest_grid(r), min_exponent);
  while (!quant::fits(r, g.e)) ++g.e;
  for (size_t c = 0; c < 3; ++c) g.o[c] = r[c].empty ? 0 : quant::steps(r[c].lo, g.e);
  return g;
}

// Per material slot, the grid of each uv axis: the coarsest that a primitive of the slot
// needs (its finest fitting grid, ≥ min_exponent), coarsened until the slot's whole range
// fits 65535 steps.
using UvGrids = std::map<std::string, UvGrid>;
void add_uv_grids(std::span<const Mesh* const> meshes, int min_exponent, UvGrids& out) {
  std::map<std::string, std::array<quant::Range, 2>> ranges;
  std::map<std::string, std::array<int, 2>> needs;
  for (const Mesh* m : meshes)
    for (const MeshPrimitive& p : m->primitives) {
      if (!drawable(p) || p.uvs.empty()) continue;
      std::array<quant::Range, 2> own;
      for (const glm::vec2& uv : p.uvs) own[0].add(uv.x), own[1].add(uv.y);
      auto [it, fresh] = needs.try_emplace(p.material, std::array<int, 2>{min_exponent, min_exponent});
      auto& all = ranges[p.material];
      for (size_t c = 0; c < 2; ++c) {
        it->second[c] = std::max(it->second[c], quant::finest_grid(std::span(&own[c], 1)));
        if (!own[c].empty) all[c].add(own[c].lo), all[c].add(own[c].hi);
      }
    }
  for (auto& [slot, e] : needs) {
    UvGrid g;
    for (size_t c = 0; c < 2; ++c) {
      const quant::Range& r = ranges[slot][c];
      g.e[c] = e[c];
      while (!quant::fits(std::span(&r, 1), g.e[c])) ++g.e[c];
      g.o[c] = r.empty ? 0 : quant::steps(r.lo, g.e[c]);
    }
    out[slot] = g;
  }
}

// ---- encoded pool: every mesh of the scene, encoded once -------------------------------

struct EncodedPrimitive {
  const MeshPrimitive* src = nullptr;
  DracoPrimitive draco;
  std::map<std::string, std::string> meshopt_attributes;  // semantic → compressed stream
  std::string meshopt_indices;
  // quantised meshopt: the grids, and POSITION's accessor min/max in grid steps
  bool quantized = false;
  PositionGrid position;
  UvGrid uv;
  std::array<int64_t, 3> qmin{}, qmax{};
};
using EncodedMesh = std::vector<EncodedPrimitive>;

struct EncodedPool {
  std::vector<std::vector<EncodedMesh>> models;  // [model][lod]
  std::vector<PositionGrid> model_grids;         // [model] (quantised meshopt)
  std::vector<EncodedMesh> terrain;
  std::vector<PositionGrid> terrain_grids;       // [tile] (quantised meshopt)
  UvGrids uv_grids;                              // per material slot (quantised meshopt)
  std::map<std::filesystem::path, std::string> textures;  // file → bytes
  double seconds = 0;
};

// What encode_mesh needs besides the mesh.
struct EncodeSettings {
  Codec codec = Codec::kNone;
  const ExportParams* params = nullptr;
  const UvGrids* uv = nullptr;  // quantised meshopt: the grids of the slots
};

void encode_meshopt_quantized(const MeshPrimitive& p, const EncodeSettings& s, EncodedPrimitive& e) {
  const size_t n = p.positions.size();
  e.quantized = true;
  // POSITION: uint16 × 3 padded to 8 bytes (vertex attributes are 4-byte aligned)
  std::vector<uint16_t> q(4 * n, 0);
  e.qmin = {65535, 65535, 65535};
  e.qmax = {0, 0, 0};
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 3; ++c) {
      const int64_t v = quant::steps(p.positions[i][static_cast<int>(c)], e.position.e) - e.position.o[c];
      SYLVA_CHECK(v >= 0 && v <= quant::kMaxSteps);
      q[4 * i + c] = static_cast<uint16_t>(v);
      e.qmin[c] = std::min(e.qmin[c], v), e.qmax[c] = std::max(e.qmax[c], v);
    }
  e.meshopt_attributes["POSITION"] = meshopt_encode_vertices(q.data(), n, 8);
  const int bits = s.params->meshopt.normal_bits;
  const size_t oct_stride = bits <= 8 ? 4 : 8;
  if (!p.normals.empty()) {
    std::vector<float> xyzw(4 * n, 0.0f);
    for (size_t i = 0; i < n; ++i) std::memcpy(&xyzw[4 * i], &p.normals[i].x, 12);
    e.meshopt_attributes["NORMAL"] =
        meshopt_encode_vertices(meshopt_filter_oct(xyzw.data(), n, bits).data(), n, oct_stride);
  }
  if (s.params->tangents && !p.tangents.empty())
    e.meshopt_attributes["TANGENT"] = meshopt_encode_vertices(
        meshopt_filter_oct(&p.tangents[0].x, n, bits).data(), n, oct_stride);
  if (!p.uvs.empty()) {
    e.uv = s.uv->at(p.material);
    std::vector<uint16_t> t(2 * n);
    for (size_t i = 0; i < n; ++i)
      for (size_t c = 0; c < 2; ++c) {
        const int64_t v = quant::steps(p.uvs[i][static_cast<int>(c)], e.uv.e[c]) - e.uv.o[c];
        SYLVA_CHECK(v >= 0 && v <= quant::kMaxSteps);
        t[2 * i + c] = static_cast<uint16_t>(v);
      }
    e.meshopt_attributes["TEXCOORD_0"] = meshopt_encode_vertices(t.data(), n, 4);
  }
}

EncodedMesh encode_mesh(const Mesh& mesh, const EncodeSettings& s, const PositionGrid* grid) {
  EncodedMesh out;
  for (const MeshPrimitive& p : mesh.primitives) {
    if (!drawable(p)) continue;
    EncodedPrimitive e;
    e.src = &p;
    const size_t n = p.positions.size();
    if (s.codec == Codec::kDraco) {
      e.draco = draco_encode(p, s.params->draco, s.params->tangents);
    } else if (s.codec == Codec::kMeshopt) {
      SYLVA_CHECK(grid != nullptr);
      e.position = *grid;
      encode_meshopt_quantized(p, s, e);
      e.meshopt_indices = meshopt_encode_indices(p.indices.data(), p.indices.size(), n);
    }
    out.push_back(std::move(e));
  }
  return out;
}


std::string image_mime(const std::string& bytes, const std::filesystem::path& file) {
  if (bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0)
    return "image/png";
  if (bytes.size() >= 3 && std::memcmp(bytes.data(), "\xff\xd8\xff", 3) == 0)
    return "image/jpeg";
  throw InputError(SourceLoc{file.string()}, "texture is neither PNG nor JPEG");
}

EncodedPool encode_pool(const ExportScene& scene, const ExportParams& params) {
  const auto t0 = std::chrono::steady_clock::now();
  EncodedPool pool;
  EncodeSettings settings{codec_of(params), &params, &pool.uv_grids};
  // One flat job list in scene order; each job writes only its own slot.
  struct Job { const Mesh* mesh; EncodedMesh* out; size_t weight; const PositionGrid* grid; };
  pool.models.resize(scene.models.size());
  pool.model_grids.resize(scene.models.size());
  std::vector<const Mesh*> all;
  std::vector<Job> jobs;
  for (size_t m = 0; m < scene.models.size(); ++m) {
    const size_t lods = params.lods ? scene.models[m].lods.size() : 1;
    pool.models[m].resize(lods);
    std::vector<const Mesh*> chain;
    for (size_t l = 0; l < lods; ++l) chain.push_back(&scene.models[m].lods[l]);
    if (settings.codec == Codec::kMeshopt)
      pool.model_grids[m] = position_grid(chain, params.meshopt.position_grid);
    for (size_t l = 0; l < lods; ++l)
      jobs.push_back({chain[l], &pool.models[m][l], chain[l]->vertex_count(), &pool.model_grids[m]});
    all.insert(all.end(), chain.begin(), chain.end());
  }
  pool.terrain.resize(scene.terrain.size());
  pool.terrain_grids.resize(scene.terrain.size());
  for (size_t t = 0; t < scene.terrain.size(); ++t) {
    const Mesh* one[1] = {&scene.terrain[t].mesh};
    if (settings.codec == Codec::kMeshopt)
      pool.terrain_grids[t] = position_grid(one, params.meshopt.position_grid);
    jobs.push_back({one[0], &pool.terrain[t], one[0]->vertex_count(), &pool.terrain_grids[t]});
    all.push_back(one[0]);
  }
  if (settings.codec == Codec::kMeshopt) add_uv_grids(all, params.meshopt.texcoord_grid, pool.uv_grids);
  // Biggest first so that the last job to finish is a small one (order of results is
  // fixed by the slots, not by scheduling).
  std::stable_sort(jobs.begin(), jobs.end(),
                   [](const Job& a, const Job& b) { return a.weight > b.weight; });
  tbb::parallel_for(size_t(0), jobs.size(), [&](size_t i) {
    *jobs[i].out = encode_mesh(*jobs[i].mesh, settings, jobs[i].grid);
  });
  for (const auto& [name, def] : scene.materials)
    for (const auto* file : {&def.base_color_texture, &def.normal_texture})
      if (!file->empty() && !pool.textures.count(*file)) {
        std::string bytes = read_file(*file);
        image_mime(bytes, *file);
        pool.textures.emplace(*file, std::move(bytes));
      }
  pool.seconds = seconds_since(t0);
  return pool;
}

// ---- which part of the scene one file holds --------------------------------------------

struct Selection {
  std::vector<bool> terrain;                   // per terrain tile
  std::vector<std::vector<uint32_t>> members;  // per group: instance indices, in order
};

Selection select_all(const ExportScene& scene) {
  Selection s;
  s.terrain.assign(scene.terrain.size(), true);
  s.members.resize(scene.groups.size());
  for (size_t g = 0; g < scene.groups.size(); ++g) {
    s.members[g].resize(scene.groups[g].instances.size());
    for (uint32_t i = 0; i < s.members[g].size(); ++i) s.members[g][i] = i;
  }
  return s;
}

// ---- the mesh library of a tileset -----------------------------------------------------

// Every model LOD and texture, encoded once into one buffer (meshes.bin) that the glTF of
// every tile references as an external buffer: the bytes a builder would put in its BIN
// chunk for a model mesh, recorded once with their places, then referenced by offset.
struct MeshLibrary {
  std::string bytes;
  // per (model, lod): (offset, length) of every blob of its mesh, in the builder's order
  std::map<std::pair<uint32_t, size_t>, std::vector<std::pair<size_t, size_t>>> blobs;
  std::map<std::filesystem::path, std::pair<size_t, size_t>> textures;
};
enum class LibraryMode { kNone, kRecord, kUse };

// ---- the glTF document and its binary chunk --------------------------------------------

class GlbBuilder {
 public:
  // `scene`: models and materials; `content`: the groups and terrain this file holds, with
  // `terrain` their encoded meshes. kNone: self-contained .glb; kRecord: writes every model
  // mesh into `library`; kUse: model meshes and textures are views of `library` (buffer 1,
  // uri `library_uri`).
  GlbBuilder(const ExportScene& scene, const ExportScene& content, const ExportParams& params,
             const EncodedPool& pool, const std::vector<EncodedMesh>& terrain,
             MeshLibrary* library = nullptr, LibraryMode mode = LibraryMode::kNone,
             std::string library_uri = "")
      : scene_(scene), content_(content), params_(params), pool_(pool), terrain_(terrain),
        codec_(codec_of(params)), library_(library), mode_(mode),
        library_uri_(std::move(library_uri)) {}

  std::string build(const Selection& sel, ExportStats& stats);
  // kRecord: every texture and model LOD into the library.
  void record_library();
  json asset_extras;  // merged into asset.extras

 private:
  // Where a blob goes: the BIN chunk (buffer 0), or, for a model mesh, the library (its
  // BIN chunk while recording; buffer 1, at the recorded place, when used).
  std::pair<int, size_t> place(const void* data, size_t size, size_t align) {
    if (in_library_ && mode_ == LibraryMode::kUse) {
      SYLVA_CHECK(cursor_ < blobs_->size());
      const auto [offset, length] = (*blobs_)[cursor_++];
      SYLVA_CHECK_EQ(length, size);
      return {1, offset};
    }
    while (bin_.size() % align) bin_.push_back('\0');
    const size_t offset = bin_.size();
    bin_.append(static_cast<const char*>(data), size);
    if (in_library_ && mode_ == LibraryMode::kRecord) blobs_->emplace_back(offset, size);
    return {0, offset};
  }
  int fallback_buffer() const { return mode_ == LibraryMode::kUse ? 2 : 1; }
  // Appends raw bytes to the BIN chunk (or the library) as one bufferView.
  int add_view(const void* data, size_t size, int target, size_t align = 4) {
    const auto [buffer, offset] = place(data, size, align);
    json v = {{"buffer", buffer}, {"byteOffset", offset}, {"byteLength", size}};
    if (target) v["target"] = target;
    views_.push_back(std::move(v));
    return static_cast<int>(views_.size() - 1);
  }
  // EXT_meshopt_compression: compressed bytes in the BIN chunk, the view itself on the
  // fallback buffer (1), which has no data because the extension is required.
  int add_meshopt_view(const std::string& compressed, size_t count, size_t stride,
                       const char* mode, int target, const char* filter = nullptr,
                       bool view_stride = false) {
    const auto [buffer, offset] = place(compressed.data(), compressed.size(), 4);
    while (fallback_size_ % 4) ++fallback_size_;
    json v = {{"buffer", fallback_buffer()}, {"byteOffset", fallback_size_},
              {"byteLength", count * stride}};
    if (target) v["target"] = target;
    if (view_stride) v["byteStride"] = stride;  // padded elements (uint16 × 3 in 8 bytes)
    v["extensions"]["EXT_meshopt_compression"] = {
        {"buffer", buffer}, {"byteOffset", offset}, {"byteLength", compressed.size()},
        {"byteStride", stride}, {"count", count}, {"mode", mode}};
    if (filter) v["extensions"]["EXT_meshopt_compression"]["filter"] = filter;
    fallback_size_ += count * stride;
    used_.insert("EXT_meshopt_compression");
    required_.insert("EXT_meshopt_compression");
    views_.push_back(std::move(v));
    return static_cast<int>(views_.size() - 1);
  }
  int add_accessor(json a) {
    accessors_.push_back(std::move(a));
    return static_cast<int>(accessors_.size() - 1);
  }
  // A vertex or instance stream: plain, or meshopt-compressed when that codec is chosen.
  int stream_view(const void* data, size_t count, size_t stride, int target,
                  const std::string* compressed = nullptr) {
    if (codec_ == Codec::kMeshopt) {
      if (compressed) return add_meshopt_view(*compressed, count, stride, "ATTRIBUTES", target);
      return add_meshopt_view(meshopt_encode_vertices(data, count, stride), count, stride,
                              "ATTRIBUTES", target);
    }
    return add_view(data, count * stride, target);
  }

  int material(const std::string& slot, const MeshPrimitive& first_user,
               const UvGrid* uv = nullptr);
  // Compressed instance streams: every group's elements of one attribute are appended to
  // one stream, compressed as one EXT_meshopt_compression view when the file is built, and
  // each group's accessor reads its part by byteOffset. One view per attribute instead of
  // one per group and attribute: ~200 bytes of JSON less per stream (1.3 MB on the default
  // scene's 1677 groups), and the codec sees longer runs.
  struct PackedStream {
    size_t stride = 0;
    const char* filter = nullptr;
    std::string elements;  // filtered, not yet compressed
    size_t count = 0;
    std::vector<int> accessors;
  };
  static constexpr size_t kPackedTranslation = 0, kPackedRotation = 1, kPackedScale = 2,
                          kPackedFeatureId = 3;
  int packed_accessor(size_t stream, const std::string& elements, size_t n, int component,
                      const char* type, bool normalized) {
    static constexpr size_t strides[4] = {12, 8, 12, 4};
    static constexpr const char* filters[4] = {"EXPONENTIAL", "QUATERNION", "EXPONENTIAL", nullptr};
    PackedStream& p = packed_[stream];
    p.stride = strides[stream], p.filter = filters[stream];
    SYLVA_CHECK_EQ(elements.size(), n * p.stride);
    json a = {{"bufferView", -1}, {"byteOffset", p.count * p.stride}, {"componentType", component},
              {"count", n}, {"type", type}};
    if (normalized) a["normalized"] = true;
    const int index = add_accessor(std::move(a));
    p.accessors.push_back(index);
    p.elements += elements;
    p.count += n;
    return index;
  }
  // Writes the packed streams' views and points their accessors at them.
  void flush_packed() {
    for (PackedStream& p : packed_) {
      if (p.count == 0) continue;
      const int view = add_meshopt_view(meshopt_encode_vertices(p.elements.data(), p.count, p.stride),
                                        p.count, p.stride, "ATTRIBUTES", 0, p.filter, true);
      for (int a : p.accessors) accessors_[static_cast<size_t>(a)]["bufferView"] = view;
      p = PackedStream{};
    }
  }
  json quantized_primitive(const EncodedPrimitive& e);
  // The dequantisation of quantised meshopt positions as a node's TRS (identity otherwise).
  void place_node(json& node, const PositionGrid* grid, const InstanceTransform* x) const;
  int texture(const std::filesystem::path& file);
  json primitive(const EncodedPrimitive& e);
  int mesh(const EncodedMesh& m, const std::string& name);
  int model_mesh(uint32_t model, size_t lod);
  int instanced_group_node(uint32_t g, const std::vector<uint32_t>& members);
  int expanded_group_node(uint32_t g, const std::vector<uint32_t>& members);
  std::vector<double> coverage(size_t lods) const;
  void add_plant_row(const PlantInfo& p);
  json metadata_extension();

  const ExportScene& scene_;
  const ExportScene& content_;
  const ExportParams& params_;
  const EncodedPool& pool_;
  const std::vector<EncodedMesh>& terrain_;
  Codec codec_;
  MeshLibrary* library_;
  LibraryMode mode_;
  std::string library_uri_;
  bool in_library_ = false;  // building a model mesh (its blobs belong to the library)
  std::vector<std::pair<size_t, size_t>>* blobs_ = nullptr;
  size_t cursor_ = 0;

  std::string bin_;
  size_t fallback_size_ = 0;
  std::array<PackedStream, 4> packed_;
  json views_ = json::array(), accessors_ = json::array(), meshes_ = json::array(),
       nodes_ = json::array(), materials_ = json::array(), textures_ = json::array(),
       images_ = json::array();
  std::set<std::string> used_, required_;
  std::map<std::pair<std::string, std::optional<UvGrid>>, int> material_index_;
  std::map<std::filesystem::path, int> texture_index_;
  std::map<std::pair<uint32_t, size_t>, int> model_mesh_index_;

  // Property table columns (EXT_structural_metadata), one row per plant in file order.
  std::vector<uint32_t> col_id_, col_stage_;
  std::vector<float> col_age_, col_height_, col_crown_;
  std::string col_species_;
  std::vector<uint32_t> col_species_offsets_{0};
};

int GlbBuilder::texture(const std::filesystem::path& file) {
  auto it = texture_index_.find(file);
  if (it != texture_index_.end()) return it->second;
  const std::string& bytes = pool_.textures.at(file);
  int view;
  if (mode_ == LibraryMode::kUse) {
    const auto [offset, length] = library_->textures.at(file);
    views_.push_back({{"buffer", 1}, {"byteOffset", offset}, {"byteLength", length}});
    view = static_cast<int>(views_.size() - 1);
  } else {
    const bool was = in_library_;
    in_library_ = false;  // a texture is a blob of its own, not of the mesh using it
    view = add_view(bytes.data(), bytes.size(), 0);
    in_library_ = was;
    if (mode_ == LibraryMode::kRecord)
      library_->textures[file] = {views_.back()["byteOffset"].get<size_t>(), bytes.size()};
  }
  images_.push_back({{"bufferView", view}, {"mimeType", image_mime(bytes, file)},
                     {"name", file.stem().string()}});
  textures_.push_back({{"sampler", 0}, {"source", images_.size() - 1}});
  const int index = static_cast<int>(textures_.size() - 1);
  texture_index_.emplace(file, index);
  return index;
}

int GlbBuilder::material(const std::string& slot, const MeshPrimitive& first_user,
                         const UvGrid* uv) {
  // one material per (slot, uv grid): a quantised slot's texture transform is its grid
  const auto key = std::make_pair(slot, uv ? std::optional<UvGrid>(*uv) : std::nullopt);
  auto it = material_index_.find(key);
  if (it != material_index_.end()) return it->second;
  MaterialDef def;
  if (auto d = scene_.materials.find(slot); d != scene_.materials.end()) {
    def = d->second;
  } else {
    def.base_color = {0.6f, 0.6f, 0.6f, 1.0f};
    def.roughness = 0.9f;
    def.alpha_mask = first_user.alpha_mask;
    def.double_sided = first_user.double_sided;
  }
  json m = {{"name", slot}};
  json& pbr = m["pbrMetallicRoughness"];
  pbr["baseColorFactor"] = {def.base_color.r, def.base_color.g, def.base_color.b,
                            def.base_color.a};
  pbr["metallicFactor"] = def.metallic;
  pbr["roughnessFactor"] = def.roughness;
  json transform;  // KHR_texture_transform: uv = offset + scale ⊙ q
  if (uv) {
    transform = {{"offset", {std::ldexp(static_cast<double>(uv->o[0]), uv->e[0]),
                             std::ldexp(static_cast<double>(uv->o[1]), uv->e[1])}},
                 {"scale", {std::ldexp(1.0, uv->e[0]), std::ldexp(1.0, uv->e[1])}}};
  }
  auto texture_info = [&](const std::filesystem::path& file) {
    json info = {{"index", texture(file)}};
    if (uv) {
      info["extensions"]["KHR_texture_transform"] = transform;
      used_.insert("KHR_texture_transform");
    }
    return info;
  };
  if (!def.base_color_texture.empty()) pbr["baseColorTexture"] = texture_info(def.base_color_texture);
  if (!def.normal_texture.empty()) m["normalTexture"] = texture_info(def.normal_texture);
  if (def.alpha_mask) {
    m["alphaMode"] = "MASK";
    m["alphaCutoff"] = def.alpha_cutoff;
  }
  if (def.double_sided) m["doubleSided"] = true;
  materials_.push_back(std::move(m));
  const int index = static_cast<int>(materials_.size() - 1);
  material_index_.emplace(key, index);
  return index;
}

json GlbBuilder::quantized_primitive(const EncodedPrimitive& e) {
  const MeshPrimitive& p = *e.src;
  json prim;
  json& attributes = prim["attributes"];
  const size_t nv = p.positions.size();
  auto attr = [&](const char* semantic, size_t stride, int component, const char* type,
                  bool normalized, const char* filter) {
    const int view = add_meshopt_view(e.meshopt_attributes.at(semantic), nv, stride, "ATTRIBUTES",
                                      kArrayBuffer, filter, true);
    json a = {{"bufferView", view}, {"componentType", component}, {"count", nv}, {"type", type}};
    if (normalized) a["normalized"] = true;
    return a;
  };
  json position = attr("POSITION", 8, kUshort, "VEC3", false, nullptr);
  position["min"] = e.qmin, position["max"] = e.qmax;
  attributes["POSITION"] = add_accessor(std::move(position));
  const bool int8 = params_.meshopt.normal_bits <= 8;
  if (e.meshopt_attributes.count("NORMAL"))
    attributes["NORMAL"] = add_accessor(attr("NORMAL", int8 ? 4 : 8, int8 ? kByte : kShort,
                                             "VEC3", true, "OCTAHEDRAL"));
  if (e.meshopt_attributes.count("TANGENT"))
    attributes["TANGENT"] = add_accessor(attr("TANGENT", int8 ? 4 : 8, int8 ? kByte : kShort,
                                              "VEC4", true, "OCTAHEDRAL"));
  if (e.meshopt_attributes.count("TEXCOORD_0"))
    attributes["TEXCOORD_0"] = add_accessor(attr("TEXCOORD_0", 4, kUshort, "VEC2", false, nullptr));
  const bool small = nv <= 65535;
  const int view = add_meshopt_view(e.meshopt_indices, p.indices.size(), small ? 2 : 4,
                                    "TRIANGLES", kElementArrayBuffer);
  prim["indices"] = add_accessor({{"bufferView", view}, {"componentType", small ? kUshort : kUint},
                                  {"count", p.indices.size()}, {"type", "SCALAR"}});
  prim["material"] = material(p.material, p, p.uvs.empty() ? nullptr : &e.uv);
  used_.insert("KHR_mesh_quantization");
  required_.insert("KHR_mesh_quantization");
  return prim;
}

void GlbBuilder::place_node(json& node, const PositionGrid* grid, const InstanceTransform* x) const {
  glm::dvec3 t(0.0), scale(1.0);
  glm::dquat r(1, 0, 0, 0);
  if (x) t = glm::dvec3(x->translation), r = glm::dquat(x->rotation), scale = glm::dvec3(x->scale);
  if (grid) {
    t += r * (scale * grid->offset());
    scale *= grid->scale();
  }
  if (x || grid) node["translation"] = {static_cast<float>(t.x), static_cast<float>(t.y),
                                        static_cast<float>(t.z)};
  if (x && x->rotation != glm::quat(1, 0, 0, 0))
    node["rotation"] = {x->rotation.x, x->rotation.y, x->rotation.z, x->rotation.w};
  if (grid || (x && x->scale != glm::vec3(1.0f)))
    node["scale"] = {static_cast<float>(scale.x), static_cast<float>(scale.y),
                     static_cast<float>(scale.z)};
}

json GlbBuilder::primitive(const EncodedPrimitive& e) {
  if (e.quantized) return quantized_primitive(e);
  const MeshPrimitive& p = *e.src;
  json prim;
  json& attributes = prim["attributes"];
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const glm::vec3& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  const json position_min = {lo.x, lo.y, lo.z}, position_max = {hi.x, hi.y, hi.z};
  const size_t nv = p.positions.size();
  const bool small = nv <= 65535;

  if (codec_ == Codec::kDraco) {
    const DracoPrimitive& d = e.draco;
    const int view = add_view(d.bytes.data(), d.bytes.size(), 0);
    auto attr = [&](const char* semantic, const char* type) {
      json a = {{"componentType", kFloat}, {"count", d.points}, {"type", type}};
      if (std::strcmp(semantic, "POSITION") == 0) a["min"] = position_min, a["max"] = position_max;
      attributes[semantic] = add_accessor(std::move(a));
    };
    attr("POSITION", "VEC3");
    if (!p.normals.empty()) attr("NORMAL", "VEC3");
    if (d.attribute_ids.count("TANGENT")) attr("TANGENT", "VEC4");
    if (!p.uvs.empty()) attr("TEXCOORD_0", "VEC2");
    prim["indices"] = add_accessor({{"componentType", d.points <= 65535 ? kUshort : kUint},
                                    {"count", size_t(d.faces) * 3}, {"type", "SCALAR"}});
    json ext = {{"bufferView", view}, {"attributes", json::object()}};
    for (const auto& [semantic, id] : d.attribute_ids) ext["attributes"][semantic] = id;
    prim["extensions"]["KHR_draco_mesh_compression"] = std::move(ext);
    used_.insert("KHR_draco_mesh_compression");
    required_.insert("KHR_draco_mesh_compression");
  } else {
    auto attr = [&](const char* semantic, const void* data, size_t stride, const char* type) {
      const std::string* compressed = nullptr;
      if (auto it = e.meshopt_attributes.find(semantic); it != e.meshopt_attributes.end())
        compressed = &it->second;
      json a = {{"bufferView", stream_view(data, nv, stride, kArrayBuffer, compressed)},
                {"componentType", kFloat}, {"count", nv}, {"type", type}};
      if (std::strcmp(semantic, "POSITION") == 0) a["min"] = position_min, a["max"] = position_max;
      attributes[semantic] = add_accessor(std::move(a));
    };
    attr("POSITION", p.positions.data(), 12, "VEC3");
    if (!p.normals.empty()) attr("NORMAL", p.normals.data(), 12, "VEC3");
    if (params_.tangents && !p.tangents.empty()) attr("TANGENT", p.tangents.data(), 16, "VEC4");
    if (!p.uvs.empty()) attr("TEXCOORD_0", p.uvs.data(), 8, "VEC2");
    int view;
    if (codec_ == Codec::kMeshopt) {
      view = add_meshopt_view(e.meshopt_indices, p.indices.size(), small ? 2 : 4, "TRIANGLES",
                              kElementArrayBuffer);
    } else if (small) {
      std::vector<uint16_t> idx(p.indices.begin(), p.indices.end());
      view = add_view(idx.data(), idx.size() * 2, kElementArrayBuffer);
    } else {
      view = add_view(p.indices.data(), p.indices.size() * 4, kElementArrayBuffer);
    }
    prim["indices"] = add_accessor({{"bufferView", view},
                                    {"componentType", small ? kUshort : kUint},
                                    {"count", p.indices.size()}, {"type", "SCALAR"}});
  }
  prim["material"] = material(p.material, p);
  return prim;
}

int GlbBuilder::mesh(const EncodedMesh& m, const std::string& name) {
  json mesh = {{"name", name}, {"primitives", json::array()}};
  for (const EncodedPrimitive& e : m) mesh["primitives"].push_back(primitive(e));
  meshes_.push_back(std::move(mesh));
  return static_cast<int>(meshes_.size() - 1);
}

int GlbBuilder::model_mesh(uint32_t model, size_t lod) {
  const auto key = std::make_pair(model, lod);
  if (auto it = model_mesh_index_.find(key); it != model_mesh_index_.end()) return it->second;
  const PooledModel& pm = scene_.models[model];
  const std::string name = pm.lods.size() > 1 ? pm.name + "#lod" + std::to_string(lod) : pm.name;
  if (mode_ != LibraryMode::kNone) {
    blobs_ = &library_->blobs[key];
    if (mode_ == LibraryMode::kRecord) blobs_->clear();
    cursor_ = 0;
    in_library_ = true;
  }
  const int index = mesh(pool_.models[model][lod], name);
  in_library_ = false;
  model_mesh_index_.emplace(key, index);
  return index;
}

std::vector<double> GlbBuilder::coverage(size_t lods) const {
  std::vector<double> c;
  double last = 0.25;
  for (size_t i = 0; i < lods; ++i) {
    last = i < params_.lod_screen_coverage.size() ? params_.lod_screen_coverage[i] : last / 2;
    c.push_back(last);
  }
  return c;
}

void GlbBuilder::add_plant_row(const PlantInfo& p) {
  col_id_.push_back(p.plant_id);
  col_stage_.push_back(p.growth_stage);
  col_age_.push_back(p.age);
  col_height_.push_back(p.height);
  col_crown_.push_back(p.crown_radius);
  col_species_ += p.species;
  col_species_offsets_.push_back(static_cast<uint32_t>(col_species_.size()));
}

json GlbBuilder::metadata_extension() {
  auto column = [&](const auto& v) {
    return json{{"values", add_view(v.data(), v.size() * sizeof(v[0]), 0, 8)}};
  };
  json props;
  props["plant_id"] = column(col_id_);
  props["species"] = {
      {"values", add_view(col_species_.data(), col_species_.size(), 0, 8)},
      {"stringOffsets", add_view(col_species_offsets_.data(), col_species_offsets_.size() * 4, 0, 8)},
      {"stringOffsetType", "UINT32"}};
  props["age"] = column(col_age_);
  props["growth_stage"] = column(col_stage_);
  props["height"] = column(col_height_);
  props["crown_radius"] = column(col_crown_);
  json schema = {
      {"id", "sylva_plants"},
      {"classes",
       {{"plant",
         {{"name", "Plant"},
          {"description", "One tree of plants.csv"},
          {"properties",
           {{"plant_id", {{"type", "SCALAR"}, {"componentType", "UINT32"},
                          {"description", "id in ecosystem/plants.csv"}}},
            {"species", {{"type", "STRING"}}},
            {"age", {{"type", "SCALAR"}, {"componentType", "FLOAT32"},
                     {"description", "age in simulation steps (ecosystem/plants.csv)"}}},
            {"growth_stage", {{"type", "SCALAR"}, {"componentType", "UINT32"}}},
            {"height", {{"type", "SCALAR"}, {"componentType", "FLOAT32"},
                        {"description", "metres"}}},
            {"crown_radius", {{"type", "SCALAR"}, {"componentType", "FLOAT32"},
                              {"description", "metres"}}}}}}}}}};
  json table = {{"name", "plants"}, {"class", "plant"}, {"count", col_id_.size()},
                {"properties", std::move(props)}};
  return {{"schema", std::move(schema)}, {"propertyTables", json::array({std::move(table)})}};
}

int GlbBuilder::instanced_group_node(uint32_t g, const std::vector<uint32_t>& members) {
  const InstanceGroup& group = content_.groups[g];
  const size_t n = members.size();
  std::vector<float> t(3 * n), r(4 * n), s(3 * n), ids;
  // quantised positions: the dequantisation folded into every instance (see PositionGrid)
  const PositionGrid* grid = codec_ == Codec::kMeshopt ? &pool_.model_grids[group.model] : nullptr;
  for (size_t k = 0; k < n; ++k) {
    const InstanceTransform& x = group.instances[members[k]];
    std::memcpy(&t[3 * k], &x.translation.x, 12);
    const float q[4] = {x.rotation.x, x.rotation.y, x.rotation.z, x.rotation.w};
    std::memcpy(&r[4 * k], q, 16);
    std::memcpy(&s[3 * k], &x.scale.x, 12);
    if (grid) {
      const glm::dvec3 scale(x.scale);
      const glm::dvec3 moved = glm::dvec3(x.translation) + glm::dquat(x.rotation) * (scale * grid->offset());
      for (int c = 0; c < 3; ++c) {
        t[3 * k + static_cast<size_t>(c)] = static_cast<float>(moved[c]);
        s[3 * k + static_cast<size_t>(c)] = static_cast<float>(scale[c] * grid->scale());
      }
    }
  }
  const InstanceParams& ip = params_.instances;
  const bool squeeze = ip.compress && codec_ != Codec::kNone;
  json attributes;
  auto vec_accessor = [&](int view, int component, const char* type, bool normalized) {
    json a = {{"bufferView", view}, {"componentType", component}, {"count", n}, {"type", type}};
    if (normalized) a["normalized"] = true;
    return add_accessor(std::move(a));
  };
  // Lossy filtered streams when squeezing (packed into one view per attribute for the whole
  // file, see packed_accessor); plain float streams otherwise.
  if (squeeze) {
    attributes["TRANSLATION"] = packed_accessor(kPackedTranslation, meshopt_filter_exp(t.data(), n, 12, ip.translation_bits),
                                                n, kFloat, "VEC3", false);
    attributes["ROTATION"] = packed_accessor(kPackedRotation, meshopt_filter_quat(r.data(), n, ip.rotation_bits),
                                             n, kShort, "VEC4", true);
    attributes["SCALE"] = packed_accessor(kPackedScale, meshopt_filter_exp(s.data(), n, 12, ip.scale_bits),
                                          n, kFloat, "VEC3", false);
  } else {
    attributes["TRANSLATION"] = vec_accessor(stream_view(t.data(), n, 12, 0), kFloat, "VEC3", false);
    attributes["ROTATION"] = vec_accessor(stream_view(r.data(), n, 16, 0), kFloat, "VEC4", false);
    attributes["SCALE"] = vec_accessor(stream_view(s.data(), n, 12, 0), kFloat, "VEC3", false);
  }
  const bool plants = params_.metadata && !group.plants.empty();
  if (plants) {
    for (size_t k = 0; k < n; ++k) {
      ids.push_back(static_cast<float>(col_id_.size()));
      add_plant_row(group.plants[members[k]]);
    }
    // Feature ids are exact integers: meshopt without a filter is lossless.
    attributes["_FEATURE_ID_0"] =
        squeeze ? packed_accessor(kPackedFeatureId, std::string(reinterpret_cast<const char*>(ids.data()), 4 * n),
                                  n, kFloat, "SCALAR", false)
                : vec_accessor(stream_view(ids.data(), n, 4, 0), kFloat, "SCALAR", false);
  }
  const PooledModel& model = scene_.models[group.model];
  // a group of a tile shows one LOD (the tileset's refinement picks it); else the chain
  const size_t lods = group.lod >= 0 ? 1 : params_.lods ? model.lods.size() : 1;
  const size_t first_lod = group.lod >= 0 ? static_cast<size_t>(group.lod) : 0;
  auto make_node = [&](size_t lod) {
    lod += first_lod;
    json node = {{"mesh", model_mesh(group.model, lod)}};
    node["name"] = lod == first_lod ? group.name : group.name + "#lod" + std::to_string(lod);
    node["extensions"]["EXT_mesh_gpu_instancing"] = {{"attributes", attributes}};
    if (plants)
      node["extensions"]["EXT_instance_features"] = {
          {"featureIds", json::array({{{"featureCount", n}, {"attribute", 0},
                                       {"propertyTable", 0}}})}};
    return node;
  };
  used_.insert("EXT_mesh_gpu_instancing");
  json primary = make_node(0);
  if (lods > 1) {
    json ids_json = json::array();
    for (size_t l = 1; l < lods; ++l) {
      nodes_.push_back(make_node(l));
      ids_json.push_back(nodes_.size() - 1);
    }
    primary["extensions"]["MSFT_lod"] = {{"ids", ids_json}};
    primary["extras"]["MSFT_screencoverage"] = coverage(lods);
    used_.insert("MSFT_lod");
  }
  nodes_.push_back(std::move(primary));
  return static_cast<int>(nodes_.size() - 1);
}

json plant_extras(const PlantInfo& p) {
  return {{"plant_id", p.plant_id}, {"species", p.species}, {"age", p.age},
          {"growth_stage", p.growth_stage}, {"height", p.height},
          {"crown_radius", p.crown_radius}};
}

int GlbBuilder::expanded_group_node(uint32_t g, const std::vector<uint32_t>& members) {
  const InstanceGroup& group = content_.groups[g];
  const PooledModel& model = scene_.models[group.model];
  const size_t lods = params_.lods ? model.lods.size() : 1;
  json children = json::array();
  for (uint32_t i : members) {
    const InstanceTransform& x = group.instances[i];
    const PositionGrid* grid = codec_ == Codec::kMeshopt ? &pool_.model_grids[group.model] : nullptr;
    auto make_node = [&](size_t lod) {
      json node = {{"mesh", model_mesh(group.model, lod)}};
      place_node(node, grid, &x);
      return node;
    };
    json node = make_node(0);
    node["name"] = group.name + "/" + std::to_string(i);
    if (params_.metadata && !group.plants.empty()) node["extras"] = plant_extras(group.plants[i]);
    if (lods > 1) {
      json ids_json = json::array();
      for (size_t l = 1; l < lods; ++l) {
        nodes_.push_back(make_node(l));
        ids_json.push_back(nodes_.size() - 1);
      }
      node["extensions"]["MSFT_lod"] = {{"ids", ids_json}};
      node["extras"]["MSFT_screencoverage"] = coverage(lods);
      used_.insert("MSFT_lod");
    }
    nodes_.push_back(std::move(node));
    children.push_back(nodes_.size() - 1);
  }
  nodes_.push_back({{"name", group.name}, {"children", std::move(children)}});
  return static_cast<int>(nodes_.size() - 1);
}

std::string GlbBuilder::build(const Selection& sel, ExportStats& stats) {
  json roots = json::array();
  // ---- terrain
  json terrain_children = json::array();
  for (size_t t = 0; t < content_.terrain.size(); ++t) {
    if (!sel.terrain[t] || terrain_[t].empty()) continue;
    json node = {{"name", content_.terrain[t].name},
                 {"mesh", mesh(terrain_[t], content_.terrain[t].name)}};
    if (terrain_[t][0].quantized) place_node(node, &terrain_[t][0].position, nullptr);
    nodes_.push_back(std::move(node));
    terrain_children.push_back(nodes_.size() - 1);
  }
  // ---- trees, then ground cover
  json branch[2] = {json::array(), json::array()};
  for (int pass = 0; pass < 2; ++pass) {
    const ModelKind kind = pass == 0 ? ModelKind::kTree : ModelKind::kGroundCover;
    for (uint32_t g = 0; g < content_.groups.size(); ++g) {
      const InstanceGroup& group = content_.groups[g];
      if (scene_.models[group.model].kind != kind || sel.members[g].empty()) continue;
      const int node = params_.instancing ? instanced_group_node(g, sel.members[g])
                                          : expanded_group_node(g, sel.members[g]);
      branch[pass].push_back(node);
      stats.instances += sel.members[g].size();
      (kind == ModelKind::kTree ? stats.plants : stats.ground_cover) += sel.members[g].size();
      if (params_.instancing) ++stats.instanced_nodes;
    }
  }
  if (mode_ == LibraryMode::kUse && stats.plants > (size_t(1) << 24))
    throw LimitError("one tile holds " + std::to_string(stats.plants) +
                     " trees, more than float32 feature ids count exactly (16777216); "
                     "use deeper leaves with --set export.tiles=N");
  if (mode_ == LibraryMode::kNone && stats.instances > static_cast<size_t>(params_.max_instances))
    throw LimitError("the export holds " + std::to_string(stats.instances) +
                     " instances, more than export.max_instances = " +
                     std::to_string(params_.max_instances) +
                     "; raise it with --set export.max_instances=N (at most 16777216) or "
                     "split the forest with --tiles");
  const char* names[3] = {"terrain", "trees", "ground_cover"};
  json* lists[3] = {&terrain_children, &branch[0], &branch[1]};
  for (int i = 0; i < 3; ++i) {
    if (lists[i]->empty()) continue;
    nodes_.push_back({{"name", names[i]}, {"children", std::move(*lists[i])}});
    roots.push_back(nodes_.size() - 1);
  }

  json doc;
  std::string generator = std::string(kGenerator) + " sylva-export";
  if (!scene_.recipe_hash.empty()) generator += " recipe " + scene_.recipe_hash;
  doc["asset"] = {{"version", "2.0"}, {"generator", generator}};
  doc["asset"]["extras"] = {{"recipe_hash", scene_.recipe_hash},
                            {"compression", params_.compression},
                            {"instancing", params_.instancing},
                            {"plants", stats.plants},
                            {"ground_cover_instances", stats.ground_cover},
                            {"units", "metres, y up"}};
  for (const auto& [k, v] : asset_extras.items()) doc["asset"]["extras"][k] = v;
  if (params_.metadata && !col_id_.empty()) {
    doc["extensions"]["EXT_structural_metadata"] = metadata_extension();
    used_.insert("EXT_structural_metadata");
    used_.insert("EXT_instance_features");
  }
  doc["scene"] = 0;
  doc["scenes"] = json::array({{{"name", "forest"}, {"nodes", roots}}});
  doc["nodes"] = std::move(nodes_);
  if (!meshes_.empty()) doc["meshes"] = std::move(meshes_);
  if (!materials_.empty()) doc["materials"] = std::move(materials_);
  if (!textures_.empty()) {
    doc["textures"] = std::move(textures_);
    doc["images"] = std::move(images_);
    doc["samplers"] = json::array({{{"magFilter", 9729}, {"minFilter", 9987},
                                    {"wrapS", 10497}, {"wrapT", 10497}}});
  }
  flush_packed();
  if (!accessors_.empty()) doc["accessors"] = std::move(accessors_);
  while (bin_.size() % 4) bin_.push_back('\0');
  if (!views_.empty()) doc["bufferViews"] = std::move(views_);
  json buffers = json::array();
  if (mode_ == LibraryMode::kUse) {
    // GLB: buffer 0 is the BIN chunk; then the shared library, then meshopt's fallback
    if (bin_.empty()) bin_.assign(4, '\0');
    buffers.push_back({{"byteLength", bin_.size()}});
    buffers.push_back({{"uri", library_uri_}, {"byteLength", library_->bytes.size()}});
  } else if (!bin_.empty()) {
    buffers.push_back({{"byteLength", bin_.size()}});
  }
  if (fallback_size_ > 0) {
    if (buffers.empty()) buffers.push_back({{"byteLength", 0}});
    buffers.push_back({{"byteLength", fallback_size_},
                       {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  }
  if (!buffers.empty()) doc["buffers"] = std::move(buffers);
  if (!used_.empty()) doc["extensionsUsed"] = std::vector<std::string>(used_.begin(), used_.end());
  if (!required_.empty())
    doc["extensionsRequired"] = std::vector<std::string>(required_.begin(), required_.end());

  stats.meshes = doc.contains("meshes") ? doc["meshes"].size() : 0;
  std::string text = doc.dump();
  while (text.size() % 4) text.push_back(' ');
  auto u32 = [](std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  const size_t total = 12 + 8 + text.size() + (bin_.empty() ? 0 : 8 + bin_.size());
  if (total > std::numeric_limits<uint32_t>::max())
    throw LimitError("the .glb would be " + std::to_string(total) +
                     " bytes, over the format's 4 GiB; split the forest with --tiles");
  std::string out;
  out.reserve(total);
  out += "glTF";
  u32(out, 2);
  u32(out, static_cast<uint32_t>(total));
  u32(out, static_cast<uint32_t>(text.size()));
  out += "JSON";
  out += text;
  if (!bin_.empty()) {
    u32(out, static_cast<uint32_t>(bin_.size()));
    out.append("BIN\0", 4);
    out += bin_;
  }
  stats.bytes = out.size();
  return out;
}

std::string assemble(const ExportScene& scene, const ExportParams& params,
                     const EncodedPool& pool, const Selection& sel, ExportStats& stats) {
  GlbBuilder builder(scene, scene, params, pool, pool.terrain);
  return builder.build(sel, stats);
}

void GlbBuilder::record_library() {
  SYLVA_CHECK(mode_ == LibraryMode::kRecord);
  for (const auto& [file, bytes] : pool_.textures) texture(file);
  for (uint32_t m = 0; m < pool_.models.size(); ++m)
    for (size_t l = 0; l < pool_.models[m].size(); ++l) model_mesh(m, l);
  while (bin_.size() % 4) bin_.push_back('\0');
  library_->bytes = std::move(bin_);
  bin_.clear();
}

void check_params(const ExportParams& params) {
  params.validate();
  if (codec_of(params) == Codec::kNone && params.compression != "none")
    throw InputError(SourceLoc{}, "'export.compression': expected none|draco|meshopt, found '" +
                                      params.compression + "'");
}

}  // namespace

std::string export_glb(const ExportScene& scene, const ExportParams& params, ExportStats* stats) {
  check_params(params);
  scene.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const EncodedPool pool = encode_pool(scene, params);
  ExportStats local;
  std::string bytes = assemble(scene, params, pool, select_all(scene), local);
  local.encode_seconds = pool.seconds;
  local.total_seconds = seconds_since(t0);
  if (stats) *stats = local;
  return bytes;
}

TiledExport export_tiles(const ExportScene& scene, const ExportParams& params) {
  check_params(params);
  scene.validate();
  SYLVA_CHECK(params.tiles > 0);
  const EncodedPool pool = encode_pool(scene, params);
  const Bounds b = scene_bounds(scene);
  const int level = params.tiles, n = 1 << level;
  auto cell = [&](float v, float lo, float hi) {
    if (!(hi > lo)) return 0;
    const int c = static_cast<int>(std::floor((v - lo) / (hi - lo) * static_cast<float>(n)));
    return std::clamp(c, 0, n - 1);
  };
  auto tile_of = [&](const glm::vec3& p) {
    return cell(p.z, b.min.z, b.max.z) * n + cell(p.x, b.min.x, b.max.x);
  };
  std::vector<Selection> sel(static_cast<size_t>(n) * static_cast<size_t>(n));
  for (Selection& s : sel) {
    s.terrain.assign(scene.terrain.size(), false);
    s.members.resize(scene.groups.size());
  }
  for (size_t t = 0; t < scene.terrain.size(); ++t) {
    Bounds tb;
    for (const MeshPrimitive& p : scene.terrain[t].mesh.primitives)
      for (const glm::vec3& v : p.positions) tb.add(v);
    if (!tb.empty) sel[static_cast<size_t>(tile_of((tb.min + tb.max) * 0.5f))].terrain[t] = true;
  }
  for (size_t g = 0; g < scene.groups.size(); ++g)
    for (uint32_t i = 0; i < scene.groups[g].instances.size(); ++i)
      sel[static_cast<size_t>(tile_of(scene.groups[g].instances[i].translation))].members[g]
          .push_back(i);

  TiledExport out;
  std::vector<std::vector<bool>> has(static_cast<size_t>(n), std::vector<bool>(static_cast<size_t>(n)));
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const Selection& s = sel[static_cast<size_t>(y * n + x)];
      size_t count = 0;
      for (const auto& m : s.members) count += m.size();
      const bool any_terrain = std::find(s.terrain.begin(), s.terrain.end(), true) != s.terrain.end();
      if (count == 0 && !any_terrain) continue;
      ExportStats st;
      TileFile f;
      f.level = level, f.x = x, f.y = y;
      f.path = tile_file(level, x, y);
      f.bytes = assemble(scene, params, pool, s, st);
      f.instances = count;
      has[static_cast<size_t>(y)][static_cast<size_t>(x)] = true;
      out.tiles.push_back(std::move(f));
    }

  // 3D Tiles 1.1: glTF content is y-up, tiles are z-up: (x, y, z)_gltf → (x, −z, y).
  const float ext_x = b.max.x - b.min.x, ext_z = b.max.z - b.min.z;
  const float cy = 0.5f * (b.min.y + b.max.y), hy = std::max(0.5f * (b.max.y - b.min.y), 0.01f);
  const double diag = std::sqrt(double(ext_x) * ext_x + double(ext_z) * ext_z +
                                4.0 * double(hy) * hy);
  std::function<json(int, int, int)> node = [&](int l, int x, int y) -> json {
    const int span = 1 << (level - l);  // leaves covered per side
    bool any = false;
    for (int yy = y * span; yy < (y + 1) * span && !any; ++yy)
      for (int xx = x * span; xx < (x + 1) * span && !any; ++xx)
        any = has[static_cast<size_t>(yy)][static_cast<size_t>(xx)];
    if (!any) return nullptr;
    const float sx = ext_x / static_cast<float>(1 << l), sz = ext_z / static_cast<float>(1 << l);
    const float cx = b.min.x + (static_cast<float>(x) + 0.5f) * sx;
    const float cz = b.min.z + (static_cast<float>(y) + 0.5f) * sz;
    const float hx = std::max(0.5f * sx, 0.01f), hz = std::max(0.5f * sz, 0.01f);
    json t = {{"boundingVolume", {{"box", {cx, -cz, cy, hx, 0, 0, 0, hz, 0, 0, 0, hy}}}},
              {"geometricError", l == level ? 0.0 : diag / double(1 << (l + 1))}};
    if (l == level) {
      t["content"] = {{"uri", tile_file(level, x, y)}};
    } else {
      json children = json::array();
      for (int dy = 0; dy < 2; ++dy)
        for (int dx = 0; dx < 2; ++dx) {
          json c = node(l + 1, 2 * x + dx, 2 * y + dy);
          if (!c.is_null()) children.push_back(std::move(c));
        }
      t["children"] = std::move(children);
    }
    return t;
  };
  json root = node(0, 0, 0);
  if (root.is_null()) root = {{"boundingVolume", {{"box", {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}}}},
                              {"geometricError", 0.0}};
  root["refine"] = "ADD";
  json tileset = {{"asset", {{"version", "1.1"}, {"generator", std::string(kGenerator)}}},
                  {"geometricError", diag},
                  {"root", std::move(root)}};
  tileset["asset"]["extras"] = {{"recipe_hash", scene.recipe_hash},
                                {"quadtree_level", level}};
  out.tileset_json = tileset.dump(1) + "\n";
  return out;
}

struct TileEncoder::Impl {
  const ExportScene& models;
  ExportParams params;
  EncodedPool pool;
  MeshLibrary library;
};

TileEncoder::TileEncoder(const ExportScene& models, const ExportParams& params)
    : impl_(new Impl{models, params, {}, {}}) {
  check_params(params);
  impl_->pool = encode_pool(models, params);
  const ExportScene none;
  GlbBuilder recorder(models, none, impl_->params, impl_->pool, impl_->pool.terrain,
                      &impl_->library, LibraryMode::kRecord);
  recorder.record_library();
}

TileEncoder::~TileEncoder() = default;

const std::string& TileEncoder::library() const { return impl_->library.bytes; }
double TileEncoder::encode_seconds() const { return impl_->pool.seconds; }

std::string TileEncoder::encode(const ExportScene& content, const std::string& library_uri,
                                const std::map<std::string, std::string>& extras,
                                ExportStats* stats) const {
  const auto t0 = std::chrono::steady_clock::now();
  // terrain meshes in parallel into fixed slots (bytes independent of the thread count);
  // quantised meshopt: a grid per tile and uv grids over this tile's terrain (materials
  // are per file, one per slot and grid)
  const ExportParams& params = impl_->params;
  UvGrids uv;
  std::vector<PositionGrid> grids(content.terrain.size());
  EncodeSettings settings{codec_of(params), &params, &uv};
  if (settings.codec == Codec::kMeshopt) {
    std::vector<const Mesh*> all;
    for (size_t t = 0; t < content.terrain.size(); ++t) {
      all.push_back(&content.terrain[t].mesh);
      grids[t] = position_grid(std::span(&all.back(), 1), params.meshopt.position_grid);
    }
    add_uv_grids(all, params.meshopt.texcoord_grid, uv);
  }
  std::vector<EncodedMesh> terrain(content.terrain.size());
  tbb::parallel_for(size_t(0), terrain.size(), [&](size_t t) {
    terrain[t] = encode_mesh(content.terrain[t].mesh, settings, &grids[t]);
  });
  GlbBuilder builder(impl_->models, content, impl_->params, impl_->pool, terrain,
                     &impl_->library, LibraryMode::kUse, library_uri);
  for (const auto& [k, v] : extras) builder.asset_extras[k] = v;
  ExportStats local;
  std::string bytes = builder.build(select_all(content), local);
  local.total_seconds = seconds_since(t0);
  if (stats) *stats = local;
  return bytes;
}

namespace {

// asset.generator of a Sylva glTF binary or tileset ("" when the file is not one).
std::string generator_of(const std::filesystem::path& file, bool glb) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return "";
  json doc;
  if (glb) {
    std::ifstream in(file, std::ios::binary);
    char head[20];
    if (!in.read(head, 20) || std::memcmp(head, "glTF", 4) != 0 || std::memcmp(head + 16, "JSON", 4) != 0)
      return "";
    uint32_t len;
    std::memcpy(&len, head + 12, 4);
    if (len > (uint32_t{1} << 28)) return "";
    std::string text(len, '\0');
    if (!in.read(text.data(), len)) return "";
    doc = json::parse(text, nullptr, false);
  } else {
    doc = json::parse(read_file(file), nullptr, false);
  }
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("asset") || !doc["asset"].is_object())
    return "";
  const json g = doc["asset"].value("generator", json());
  return g.is_string() ? g.get<std::string>() : "";
}

// Every content uri of a tileset's tiles (3D Tiles 1.0 `content` and 1.1 `contents`).
void content_uris(const json& tile, std::vector<std::string>& out) {
  if (!tile.is_object()) return;
  auto add = [&](const json& c) {
    if (c.is_object() && c.contains("uri") && c["uri"].is_string()) out.push_back(c["uri"]);
  };
  if (tile.contains("content")) add(tile["content"]);
  if (tile.contains("contents") && tile["contents"].is_array())
    for (const json& c : tile["contents"]) add(c);
  if (tile.contains("children") && tile["children"].is_array())
    for (const json& c : tile["children"]) content_uris(c, out);
}

// `uri` resolved inside `dir`; empty when it would leave it (absolute, "..", a scheme).
std::filesystem::path inside(const std::filesystem::path& dir, const std::string& uri) {
  if (uri.empty() || uri.find(':') != std::string::npos) return {};
  const std::filesystem::path rel = std::filesystem::path(uri).lexically_normal();
  if (rel.is_absolute() || rel.empty() || *rel.begin() == "..") return {};
  return dir / rel;
}

bool is_sylva(const std::string& generator) {
  return generator.rfind(std::string(kGenerator), 0) == 0;
}

}  // namespace

void remove_outputs_of_other_format(const std::filesystem::path& dir, const std::string& keep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (keep == "3dtiles") {
    const fs::path forest = dir / dataset::kForestName;
    const std::string g = generator_of(forest, true);
    if (is_sylva(g) && g.find("sylva-export") != std::string::npos) fs::remove(forest, ec);
    return;
  }
  SYLVA_CHECK(keep == "glb");
  const fs::path tileset = dir / dataset::kTilesetName;
  if (!is_sylva(generator_of(tileset, false))) return;
  const json doc = json::parse(read_file(tileset), nullptr, false);
  std::vector<std::string> uris;
  content_uris(doc.value("root", json()), uris);
  std::set<fs::path> folders;
  for (const std::string& u : uris) {
    const fs::path f = inside(dir, u);
    if (f.empty()) continue;
    fs::remove(f, ec);
    for (fs::path p = f.parent_path(); p != dir && p.has_relative_path() && p.string().size() > dir.string().size();
         p = p.parent_path())
      folders.insert(p);
  }
  // deepest first; a folder that still holds anything stays
  for (auto it = folders.rbegin(); it != folders.rend(); ++it)
    if (fs::is_directory(*it, ec) && fs::is_empty(*it, ec)) fs::remove(*it, ec);
  const json extras = doc["asset"].value("extras", json::object());
  if (extras.is_object() && extras.contains("mesh_library") && extras["mesh_library"].is_string()) {
    const fs::path lib = inside(dir, extras["mesh_library"]);
    if (!lib.empty()) fs::remove(lib, ec);
  }
  fs::remove(tileset, ec);
}

ExportStats write_export(const ExportScene& scene, const ExportParams& params,
                         const std::filesystem::path& out) {
  ExportStats stats;
  const std::string bytes = export_glb(scene, params, &stats);
  TiledExport tiled;
  if (params.tiles > 0) tiled = export_tiles(scene, params);
  // Everything is built before the first byte is written.
  const std::filesystem::path dir = out.parent_path();
  if (!dir.empty()) std::filesystem::create_directories(dir);
  write_file_atomic(out, bytes);
  // an earlier export's tileset (3dtiles, or glb tiles of another level) goes before the
  // new tiles are written
  remove_outputs_of_other_format(dir.empty() ? std::filesystem::path(".") : dir, "glb");
  if (params.tiles > 0) {
    for (const TileFile& f : tiled.tiles) {
      const std::filesystem::path p = dir / f.path;
      std::filesystem::create_directories(p.parent_path());
      write_file_atomic(p, f.bytes);
    }
    write_file_atomic(dir / dataset::kTilesetName, tiled.tileset_json);
  }
  return stats;
}

}  // namespace sylva::exporter
