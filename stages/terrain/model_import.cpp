#include "stages/terrain/model_import.h"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"

namespace sylva::terrain {

namespace {

glm::vec3 unit_or(glm::vec3 v, glm::vec3 fallback) {
  const float len = std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
  if (!(len > 1e-20f) || !std::isfinite(len)) return fallback;
  return v / len;
}

// Any unit vector perpendicular to n.
glm::vec3 perpendicular(glm::vec3 n) {
  glm::vec3 a = std::abs(n.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  glm::vec3 t = a - n * (n.x * a.x + n.y * a.y + n.z * a.z);
  return unit_or(t, {0, 0, 1});
}

struct TextureSlot {
  aiTextureType type;
  const char* name;
};
constexpr TextureSlot kSlots[] = {
    {aiTextureType_DIFFUSE, "diffuse"},     {aiTextureType_BASE_COLOR, "diffuse"},
    {aiTextureType_NORMALS, "normal"},      {aiTextureType_HEIGHT, "normal"},
    {aiTextureType_SPECULAR, "glossiness"}, {aiTextureType_SHININESS, "glossiness"},
};

std::string safe_file_name(std::string s) {
  for (char& c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_')) c = '_';
  return s.empty() ? std::string("texture") : s;
}

}  // namespace

ImportedModel import_model(const std::filesystem::path& path, const std::string& name,
                           const std::string& material) {
  const std::string shown = path.generic_string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(SourceLoc{shown}, "external model not found or not a regular file");
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_GenSmoothNormals | aiProcess_CalcTangentSpace |
                         aiProcess_PreTransformVertices | aiProcess_SortByPType |
                         aiProcess_FlipUVs | aiProcess_ValidateDataStructure;
  const aiScene* scene = importer.ReadFile(path.string(), flags);
  if (!scene || (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || scene->mNumMeshes == 0) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "no meshes in the file";
    throw InputError(SourceLoc{shown}, "cannot import external model: " + why);
  }

  ImportedModel out;
  out.mesh.name = name + "_lod0";
  // Primitive per source material, in material order (deterministic).
  std::map<unsigned, MeshPrimitive> prims;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) || am->mNumVertices == 0) continue;
    MeshPrimitive& p = prims[am->mMaterialIndex];
    const bool has_uv = am->HasTextureCoords(0);
    const bool has_tan = am->HasTangentsAndBitangents();
    const uint32_t base = static_cast<uint32_t>(p.positions.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& a = am->mVertices[v];
      p.positions.emplace_back(a.x, a.y, a.z);
      glm::vec3 n = am->HasNormals() ? unit_or({am->mNormals[v].x, am->mNormals[v].y, am->mNormals[v].z}, {0, 1, 0})
                                     : glm::vec3(0, 1, 0);
      p.normals.push_back(n);
      if (has_uv) p.uvs.emplace_back(am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y);
      glm::vec3 t = has_tan ? glm::vec3(am->mTangents[v].x, am->mTangents[v].y, am->mTangents[v].z)
                            : glm::vec3(0);
      t = t - n * (t.x * n.x + t.y * n.y + t.z * n.z);  // Gram–Schmidt against the normal
      t = unit_or(t, perpendicular(n));
      float w = 1.0f;
      if (has_tan) {
        const glm::vec3 b(am->mBitangents[v].x, am->mBitangents[v].y, am->mBitangents[v].z);
        const glm::vec3 c(n.y * t.z - n.z * t.y, n.z * t.x - n.x * t.z, n.x * t.y - n.y * t.x);
        w = (c.x * b.x + c.y * b.y + c.z * b.z) < 0 ? -1.0f : 1.0f;
      }
      p.tangents.emplace_back(t, w);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k) p.indices.push_back(base + face.mIndices[k]);
    }
  }
  // Mixed meshes (some with uvs) would leave uvs shorter than positions: fill with zeros.
  for (auto& [mi, p] : prims)
    if (!p.uvs.empty() && p.uvs.size() != p.positions.size()) p.uvs.resize(p.positions.size(), {0, 0});
  if (prims.empty())
    throw InputError(SourceLoc{shown}, "cannot import external model: it holds no triangles");

  nlohmann::json textures = nlohmann::json::object();
  std::set<std::string> used_names;
  const std::filesystem::path dir = path.parent_path();
  for (auto& [mi, p] : prims) {
    const aiMaterial* am = mi < scene->mNumMaterials ? scene->mMaterials[mi] : nullptr;
    std::string source_name;
    if (am) {
      aiString s;
      if (am->Get(AI_MATKEY_NAME, s) == AI_SUCCESS) source_name = s.C_Str();
    }
    p.material = prims.size() == 1 ? material
                                   : material + "." + (source_name.empty() ? std::to_string(mi) : source_name);
    if (!am) continue;
    nlohmann::json slots = nlohmann::json::object();
    for (const auto& slot : kSlots) {
      if (slots.contains(slot.name) || am->GetTextureCount(slot.type) == 0) continue;
      aiString tp;
      if (am->GetTexture(slot.type, 0, &tp) != AI_SUCCESS) continue;
      std::string ref = tp.C_Str();
      TextureCopy copy;
      std::string file;
      if (const aiTexture* emb = scene->GetEmbeddedTexture(ref.c_str())) {
        if (emb->mHeight != 0) {
          log::warn(shown, ": skipping uncompressed embedded texture '", ref, "'");
          continue;
        }
        copy.embedded.assign(reinterpret_cast<const char*>(emb->pcData), emb->mWidth);
        file = "embedded_" + std::to_string(mi) + "_" + slot.name + "." + safe_file_name(emb->achFormatHint);
      } else {
        for (char& c : ref)
          if (c == '\\') c = '/';
        std::filesystem::path src = dir / std::filesystem::path(ref);
        if (!std::filesystem::is_regular_file(src, ec)) {
          log::warn(shown, ": texture '", ref, "' not found; the model keeps no ", slot.name, " texture");
          continue;
        }
        copy.source = src;
        file = safe_file_name(std::filesystem::path(ref).filename().string());
      }
      std::string unique = file;
      for (int k = 1; used_names.count(unique); ++k) unique = std::to_string(k) + "_" + file;
      used_names.insert(unique);
      copy.relative = "textures/" + name + "/" + unique;
      slots[slot.name] = copy.relative;
      out.textures.push_back(std::move(copy));
    }
    if (!slots.empty()) textures[p.material] = slots;
  }
  for (auto& [mi, p] : prims) out.mesh.primitives.push_back(std::move(p));
  out.mesh.extras = {{"ground_cover", "model"}, {"lod", 0},
                     {"source", path.filename().generic_string()}};
  if (!textures.empty()) out.mesh.extras["textures"] = textures;
  return out;
}

void copy_textures(const ImportedModel& model, const std::filesystem::path& mesh_dir) {
  for (const auto& t : model.textures) {
    const std::filesystem::path dest = mesh_dir / t.relative;
    std::error_code ec;
    std::filesystem::create_directories(dest.parent_path(), ec);
    if (ec) throw IoError("cannot create " + dest.parent_path().string() + ": " + ec.message());
    write_file_atomic(dest, t.source.empty() ? t.embedded : read_file(t.source));
  }
}

}  // namespace sylva::terrain
