#pragma once
// The assembled scene (written by sylva-quadtree, read by sylva-render and sylva-export):
// a complete quadtree of depth D over the terrain square, a pool of meshes with LOD chains
// and the instances that place them.
//
// Frame and units: metres, y up, right-handed; the square [-w/2, w/2]² in (x, z) centred at
// the origin. Node numbering is the terrain's (pipeline/terrain/quadtree_grid.h): level by
// level, row-major by j (along +z) then i (along +x), so node k's terrain tile is the
// terrain stage's tile of the same key.
//
// Instances are stored in Z-order (Morton order) of their leaf, so the instances below any
// node, at any level, are one contiguous range: node.first_tree .. + tree_count (the same
// for ground cover). Every node carries the bounds of its terrain tile and of every
// instance below it, which LOD selection and culling use (pipeline/scene/lod.h).
//
// File format (FORMATS.md "Scene"): magic "SYLVASCN", a version with a named constant per
// change, the producer, payload, XXH3-64; a line-oriented text twin for debugging and tests.
// Version 2 (what write_scene_file writes) is paged: the file is an index (models with the
// size and hash of every LOD file, the nodes, a ground grid, the page table) and the
// instances live in one page file per node of the page level, in a content-named folder
// beside it ("pages-<hash>/L<l>_<i>_<j>.sylvapage"), so that a reader loads only the pages
// a view needs (pipeline/scene/paged.h). Ground cover is stored quantised in the pages;
// quantise_cover() (paged.h) makes an in-memory scene equal to what readers will see.
// Version 1 (one file holding every instance) and the text twin (`sylva-scene 1`) stay
// readable; read_scene_file() returns the whole scene for any of them.
// Thread-safety: a Scene is a plain value; const use from many threads is safe.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace sylva::scene {

inline constexpr char kSceneMagic[] = "SYLVASCN";
// Version 1: first release, one file holding every instance (encode_scene_binary).
inline constexpr uint32_t kSceneVersion1 = 1;
// Version 2: the paged scene, an index file plus one page file per node of the page level.
inline constexpr uint32_t kSceneVersion2 = 2;
inline constexpr uint32_t kSceneVersion = kSceneVersion2;  // what write_scene_file writes
// First line of the text twin: "sylva-scene <version>". The twin is the single-file form
// and keeps version 1.
inline constexpr char kSceneTextTag[] = "sylva-scene";
inline constexpr uint32_t kSceneTextVersion = kSceneVersion1;
// Deepest quadtree a scene file may hold (4^12 ≈ 16.8 M leaves).
inline constexpr int kMaxSceneDepth = 12;

enum class ModelKind : uint8_t { kTree = 0, kGroundCover = 1 };
const char* kind_name(ModelKind k);

// A pooled mesh: every instance of it shares the files.
struct PooledModel {
  ModelKind kind = ModelKind::kTree;
  std::string name;                // "oak/s3/v1", "grass"
  std::string species;             // trees: species name; ground cover: its cover type
  int32_t growth_stage = -1;       // trees: growth stage index; -1 otherwise
  int32_t variant = -1;            // trees: L-system model id; -1 otherwise
  std::vector<std::string> lods;   // dataset-relative mesh files, LOD 0 (finest) first
  bool operator==(const PooledModel&) const = default;
};

// A tree: world_from_model = translate(position) · rotation · uniform scale.
struct TreeInstance {
  uint32_t model = 0;              // index into Scene::models (a kTree model)
  uint32_t plant_id = 0;           // the id in ecosystem/plants.csv
  glm::dvec3 position{0.0};        // trunk base on the terrain (m)
  glm::dquat rotation{1, 0, 0, 0}; // unit quaternion (glm order w, x, y, z)
  double scale = 1;                // uniform scale applied to the model
  float age = 0;                   // simulation steps
  float height = 0;                // m, after scaling
  float crown_radius = 0;          // m, after scaling
  bool operator==(const TreeInstance&) const = default;
};

// A ground-cover instance (float, as the terrain stage wrote it).
struct CoverInstance {
  uint32_t model = 0;              // index into Scene::models (a kGroundCover model)
  uint32_t id = 0;                 // the terrain stage's instance id
  glm::vec3 position{0.0f};
  glm::vec4 rotation{0, 0, 0, 1};  // unit quaternion (x, y, z, w)
  glm::vec3 scale{1.0f};
  bool operator==(const CoverInstance&) const = default;
};

struct Aabb {
  glm::dvec3 min{std::numeric_limits<double>::infinity()};
  glm::dvec3 max{-std::numeric_limits<double>::infinity()};
  bool empty() const { return !(min.x <= max.x); }
  void extend(const glm::dvec3& p);
  void extend(const Aabb& b);
  bool operator==(const Aabb&) const = default;
};

struct QuadNode {
  Aabb bounds;                     // terrain tile ∪ every instance below (world, m)
  std::string tile;                // dataset-relative terrain mesh of this node ("" = none)
  uint32_t first_tree = 0, tree_count = 0;    // range in Scene::trees (Z-order)
  uint32_t first_cover = 0, cover_count = 0;  // range in Scene::cover (Z-order)
  bool operator==(const QuadNode&) const = default;
};

struct Scene {
  double width = 100;              // w (m)
  int depth = 0;                   // D
  std::vector<PooledModel> models;
  std::vector<QuadNode> nodes;     // (4^(D+1) − 1)/3, terrain numbering
  std::vector<TreeInstance> trees; // Z-order of leaves
  std::vector<CoverInstance> cover;

  bool operator==(const Scene&) const = default;

  static int64_t node_count(int depth) { return ((int64_t{1} << (2 * (depth + 1))) - 1) / 3; }
  // Level, i, j of a node index.
  static void key(int64_t index, int& level, int& i, int& j);
  static int64_t index(int level, int i, int j);
  double node_width(int level) const;
  // Centre of a node in (x, z).
  glm::dvec2 node_centre(int level, int i, int j) const;
};

// Z-order code of leaf (i, j): bits of i and j interleaved (i in the even bits).
uint64_t morton(uint32_t i, uint32_t j);

// Sorts instances into Z-order of the leaf containing their position and fills every
// node's instance ranges and bounds. `tree_bounds[k]` / `cover_bounds[k]` are the world
// bounds of trees[k] / cover[k] (before sorting, same order); the terrain tiles' bounds
// must already be in nodes[*].bounds. Stable: instances of one leaf keep their order.
void build_index(Scene& scene, const std::vector<Aabb>& tree_bounds,
                 const std::vector<Aabb>& cover_bounds);
// Recomputes every node's bounds: `base[n]` (the terrain tile's bounds of node n) ∪ the
// bounds of every instance below it; `tree_bounds[k]` / `cover_bounds[k]` are the world
// bounds of trees[k] / cover[k] in the scene's (Z-)order. build_index() ends with it; the
// quadtree stage calls it again after quantise_cover() moved the cover by < 1 mm.
void update_bounds(Scene& scene, const std::vector<Aabb>& base, const std::vector<Aabb>& tree_bounds,
                   const std::vector<Aabb>& cover_bounds);
// Leaf (i, j) containing (x, z) (clamped into the square).
void leaf_of(const Scene& scene, double x, double z, int& i, int& j);

// Checks internal consistency (node count, ranges, model indices and kinds); throws
// InputError naming `name`.
void validate(const Scene& scene, const std::string& name);
// The same checks for a scene whose instances are stored elsewhere (a paged index): the
// root's ranges must hold `trees` trees and `cover` cover instances.
void validate_index(const Scene& scene, uint64_t trees, uint64_t cover, const std::string& name);

// The single-file binary form, version 1 (every instance in one buffer): kept for the v1
// golden file, in-memory comparisons and the fuzz target. Files are written as version 2.
std::string encode_scene_binary(const Scene& scene);
std::string encode_scene_text(const Scene& scene);
// Version 1 only; a version-2 index is refused naming read_scene_file / read_scene_index.
Scene decode_scene_binary(std::string_view bytes, const std::string& name);
Scene parse_scene_text(std::string_view text, const std::string& name);

// Size and XXH3-64 of a file a scene references (LOD mesh, terrain tile); {0, 0} = not
// recorded (the file did not exist when the scene was written).
struct FileStamp {
  uint64_t bytes = 0;
  uint64_t hash = 0;
  bool operator==(const FileStamp&) const = default;
};

// Heights of the terrain on a regular grid over [-w/2, w/2]², `side` samples per side
// (2 ≤ side ≤ kMaxGroundSide, or 0 = none), row-major: heights[j·side + i] at
// x = -w/2 + i·w/(side−1), z = -w/2 + j·w/(side−1). ground_grid() (paged.h) builds it.
inline constexpr int kMaxGroundSide = 1025;
struct GroundGrid {
  int side = 0;
  std::vector<float> heights;  // m
  bool operator==(const GroundGrid&) const = default;
};

// What a version-2 file holds besides the Scene.
struct PagedSceneOptions {
  double page_width = 64;                    // m (quadtree.page_width): picks the page level
  GroundGrid ground;                         // side 0: the index holds no ground grid
  // Per model, per LOD / per node (the node's tile; {0,0} where it has none). Empty: the
  // writer stamps the files that exist relative to the scene's folder (stamp_files, paged.h).
  std::vector<std::vector<FileStamp>> lods;
  std::vector<FileStamp> tiles;
};

enum class SceneFormat { kBinary, kText };
// kBinary: the paged scene, version 2 (write_paged_scene, paged.h: pages into a fresh
// content-named folder, then the index atomically, then older pages folders removed).
// kText: the single-file text twin (atomic; pages folders beside it are removed).
// IoError on failure.
void write_scene_file(const std::filesystem::path& path, const Scene& scene, SceneFormat format,
                      const PagedSceneOptions& paged = {});
// Any form (v1 file, v2 index + its pages, text twin), the whole scene; IoError when
// unreadable (for v2: a page missing or differing from the index, naming the page file),
// InputError when malformed or when a mesh or tile it names (relative to the scene's
// folder) lies outside the dataset, the folder above the scene's (check_files_inside: a
// scene file cannot make its readers open other files).
Scene read_scene_file(const std::filesystem::path& path);
// InputError naming `name` unless every model LOD and node tile of `s`, relative to
// `scene_dir`, is a file path inside scene_dir's parent folder.
void check_files_inside(const Scene& s, const std::filesystem::path& scene_dir, const std::string& name);

// Memory the scene occupies in RAM (bytes, approximate: containers and strings).
uint64_t memory_bytes(const Scene& scene);
// Human-readable summary: counts per level, unique meshes, instances, memory.
std::string summary(const Scene& scene, uint64_t file_bytes = 0);

}  // namespace sylva::scene
