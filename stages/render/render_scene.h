#pragma once
// The renderer's input: an in-memory scene of pooled meshes drawn by instanced batches.
//
// This is the seam between the renderer and the scene format (pipeline/scene, written by
// the quadtree stage): an adapter turns a scene file into a RenderScene (scene_adapter.h),
// the species gallery builds one from mesh files (gallery_scene.h), and unit tests build
// small ones directly.
//
// Coordinates: metres, right-handed, y up (glTF). Transforms map object → world.
// Thread-safety: plain data.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "pipeline/core/hash.h"
#include "pipeline/formats/mesh_glb.h"

namespace sylva::render {

// Semantic class written to the EXR `class` channel (a dataset contract: never renumber).
enum class SemanticClass : uint32_t {
  kSky = 0,
  kTerrain = 1,
  kBark = 2,
  kLeaves = 3,
  kGrass = 4,
  kFern = 5,
  kFallenLeaf = 6,
  kTwig = 7,
  kRock = 8,  // rocks and other external models
};
inline constexpr uint32_t kClassCount = 9;
const char* class_name(SemanticClass c);

// Instance-id ranges of the EXR `instanceId` channel (a dataset contract).
//   [0, 2^30)            trees: the plant id of ecosystem/plants.csv
//   [2^30, 2^31)         terrain tiles: 2^30 + tile index; 2^31 - 1 the apron (terrain_apron.h)
//   [2^31, 2^32 - 1)     ground cover: 2^31 + ground-cover instance index (class = type)
//   2^32 - 1             sky / nothing
inline constexpr uint32_t kTreeIdEnd = 1u << 30;
inline constexpr uint32_t kTerrainIdBase = 1u << 30;
inline constexpr uint32_t kCoverIdBase = 1u << 31;
inline constexpr uint32_t kNoInstance = 0xffffffffu;

// What a mesh primitive's material slot (MeshPrimitive::material) renders as.
enum class BuiltinTexture : uint32_t {
  kNone = 0,      // constant albedo
  kLeaf = 1,      // leaf-shaped alpha mask
  kGrass = 2,     // grass blades alpha mask
  kFern = 3,      // fern frond alpha mask
  kBark = 4,      // bark grooves normal map
  kGround = 5,    // soil normal map
};

struct Material {
  SemanticClass cls = SemanticClass::kTerrain;
  glm::vec3 albedo{0.5f};   // linear RGB, multiplied with the texture
  float specular = 0;       // specular strength k_s
  BuiltinTexture texture = BuiltinTexture::kNone;
  bool double_sided = false;  // leaves, billboards: back faces drawn, normal negated
  bool alpha_mask = false;    // texture alpha < 0.5 is discarded
  // Set by RenderScene::finalize(): the material-set layer (RenderScene::layers) whose maps
  // replace the built-in texture, or -1; and whether a normal map is sampled.
  int32_t layer = -1;
  bool normal_map = false;
  bool translucent = false;  // leaves (and layers with a translucency map): back-lighting
};

// An 8-bit RGBA texture, square, row 0 = v = 0.
struct TextureImage {
  int size = 0;
  std::vector<uint8_t> rgba;  // size × size × 4
};

// One material of a material set (pipeline/materials, `materials.json`) as the renderer
// samples it: every map resampled to kMaterialLayerSize², so that all materials share one
// texture array per map kind. Colour maps keep the sRGB encoding of their PNG files (the
// GPU decodes them); alpha is linear coverage.
inline constexpr int kMaterialLayerSize = 256;
struct MaterialLayer {
  std::string name;           // bark_oak, leaf_pine, grass, fern1, terrain, ...
  TextureImage albedo;        // sRGB rgb + coverage a
  TextureImage normal;        // tangent space, rgb = n·0.5 + 0.5 (flat where the set has none)
  TextureImage translucency;  // sRGB rgb: colour of light through the leaf (= albedo if none)
  TextureImage hl2;           // linear rgb: HL2 basis coefficients (0.5 where none)
  glm::vec3 base_colour{1};   // multiplies the albedo map (glTF baseColorFactor)
  float specular = 0.04f;
  bool alpha_mask = false, double_sided = false;
  bool has_normal = false, has_translucency = false;
  Hash128 hash;               // of every map and factor (RenderScene::content_hash)
  glm::vec3 mean_albedo{1};   // mean linear albedo of the covered texels (crown impostors)
};

// The material for a slot name, matched by prefix ("bark*", "leaf*" / "needle*", "terrain*" /
// "ground*", "grass*", "fern*", "fallen_leaf*", "twig*", "rock*" / "stone*" / "model*", and
// "plain": untextured terrain for analytic tests); the primitive's double_sided/alpha_mask
// flags are OR-ed in.
// Throws InputError naming the slot (and the nearest known one) when it is unknown.
Material material_for_slot(const MeshPrimitive& primitive, const std::string& mesh_name);

struct MeshBounds {
  glm::vec3 min{0}, max{0};
  glm::vec3 centre() const { return (min + max) * 0.5f; }
  float radius() const;  // of the sphere around centre() enclosing the box
};

// One pooled mesh (a tree variant at one LOD, a terrain tile, a ground-cover model).
struct RenderMesh {
  Mesh mesh;
  std::string species;              // tree species ("" otherwise): species-specific materials
  // Per primitive: the material-set layer replacing its built-in texture, or -1 (filled by
  // attach_material_set(); empty = none).
  std::vector<int32_t> layers;
  std::vector<Material> materials;  // one per primitive; filled by finalize()
  MeshBounds bounds;                // filled by finalize()
};

enum class BatchKind : uint32_t { kTree, kTerrain, kCover };

// Instances of one pooled object, drawn at one LOD each per frame.
struct DrawBatch {
  BatchKind kind = BatchKind::kTree;
  std::vector<uint32_t> lods;                // mesh index per LOD; lods[0] is the finest
  std::vector<glm::mat4> world_from_object;  // one per instance
  std::vector<uint32_t> instance_ids;        // one per instance (ranges above)
  bool casts_shadow = true;
  // Instances a streaming visibility places that are not listed here (weights of the ground
  // cover's mean colour; not drawn from this batch).
  uint64_t streamed_instances = 0;
  // Part of the scene box (RenderScene::bounds_*: the shadow map's fit, random cameras); the
  // terrain apron, which reaches far past the terrain, is not.
  bool in_bounds = true;
};

// Trunk cylinder (for random and path cameras: never inside a trunk). Path cameras also keep
// clear of rocks and other imported ground-cover models (class rock) as such cylinders: base
// = the centre of their world box at its lowest y, radius = the box's horizontal reach from
// that centre, height = the box's.
struct Trunk {
  glm::vec3 base{0};
  float radius = 0.2f;
  float height = 5;
};

// Terrain height for camera placement: a regular grid over [x0, x0 + (nx-1)·dx] ×
// [z0, z0 + (nz-1)·dz], bilinear; heights row-major (z rows, x columns). Empty = flat 0.
struct Heightfield {
  double x0 = 0, z0 = 0, dx = 1, dz = 1;
  int nx = 0, nz = 0;
  std::vector<float> heights;
  double at(double x, double z) const;
};

// Trunks near a point, for random cameras in a scene that is not held whole in memory (a
// streaming visibility loads the pages around the point).
class TrunkQuery {
 public:
  virtual ~TrunkQuery() = default;
  // Appends every trunk whose base lies within `radius` (plus its own radius) of (x, z).
  virtual void trunks_near(double x, double z, double radius, std::vector<Trunk>& out) = 0;
  // Appends every rock or other imported ground-cover model (as a cylinder, see Trunk) that
  // comes within `radius` of (x, z). The default: a scene without any.
  virtual void rocks_near(double /*x*/, double /*z*/, double /*radius*/, std::vector<Trunk>& /*out*/) {}
};

struct RenderScene {
  std::string name;
  // Streamed (a paged scene): meshes are slots whose data a streaming Visibility loads on
  // demand (Visibility::mesh); finalize() resolves and hashes only the meshes that hold data,
  // and content_hash starts from `source_hash` (the scene index, which hashes every file).
  bool streamed = false;
  Hash128 source_hash;
  TrunkQuery* trunk_query = nullptr;  // when set, cameras ask it instead of `trunks` and `rocks`
  // The material-set layer of a primitive slot of a mesh of `species` ("" for non-trees), or
  // -1 (set by attach_material_set: streamed meshes are resolved when they are loaded).
  std::function<int32_t(const std::string& slot, const std::string& species)> layer_of_slot;
  std::vector<RenderMesh> meshes;
  std::vector<DrawBatch> batches;
  std::vector<Trunk> trunks;
  std::vector<Trunk> rocks;                // rocks and imported models (held scenes; streamed: trunk_query)
  std::vector<MaterialLayer> layers;       // material-set maps (attach_material_set())
  Heightfield ground;
  glm::vec3 bounds_min{0}, bounds_max{0};  // world box of everything (finalize(); streamed: the adapter)
  Hash128 content_hash;                    // of meshes, materials and instances (finalize())

  // Resolves materials, computes bounds and the content hash; checks every batch's
  // indices (InputError on a bad mesh index or mismatched instance arrays).
  void finalize();
  // Materials and bounds of one mesh from its data and `layers` (InputError when a slot is
  // unknown or an index is out of range); adds what the content hash covers to `h` if given.
  void resolve_mesh(RenderMesh& rm, Hasher* h = nullptr) const;
  size_t instance_count() const;
};

}  // namespace sylva::render
