#include "stages/render/scene_adapter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>

#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <glm/gtc/matrix_transform.hpp>
#include <tbb/parallel_for.h>
#include <glm/gtc/quaternion.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/scene/far_lod.h"
#include "pipeline/scene/lod.h"
#include "pipeline/scene/paged.h"
#include "pipeline/scene/scene.h"
#include "stages/render/terrain_apron.h"

namespace sylva::render {

namespace {

namespace fs = std::filesystem;

// Trunk radius of a tree for random cameras (the mesh stage's trunks are about 5 % of the
// height, never thinner than 15 cm there).
float trunk_radius(float height) { return std::max(0.15f, 0.05f * height); }
// Trunks are looked up in the pages within this much more than the clearance asked for.
constexpr double kMaxTrunkRadius = 3.0;

// Distance in (x, z) from a point to a node's square.
double square_distance(const scene::Scene& s, uint32_t node, const glm::dvec3& p) {
  int level, i, j;
  scene::Scene::key(node, level, i, j);
  const double w = s.node_width(level), half = s.width / 2;
  const double x0 = -half + i * w, z0 = -half + j * w;
  const double dx = std::max({x0 - p.x, 0.0, p.x - (x0 + w)});
  const double dz = std::max({z0 - p.z, 0.0, p.z - (z0 + w)});
  return std::sqrt(dx * dx + dz * dz);
}

// The sphere around a local box placed by `m` (the largest axis scale: cover may be scaled
// unevenly).
scene::Sphere placed_sphere(const MeshBounds& b, const glm::mat4& m) {
  const double scale = std::max({glm::length(glm::vec3(m[0])), glm::length(glm::vec3(m[1])),
                                 glm::length(glm::vec3(m[2]))});
  return {glm::dvec3(m * glm::vec4(b.centre(), 1)), b.radius() * scale};
}

// Free heap memory the renderer keeps for later frames' reads before giving it back.
constexpr size_t kHeapSlackBytes = size_t{256} << 20;

class PagedVisibility final : public Visibility, public TrunkQuery {
 public:
  struct Placed {
    glm::mat4 world_from_object;
    uint32_t id;
    uint32_t model;
  };
  struct ResidentPage {
    bool trees = false, cover = false;  // which parts are loaded
    std::vector<Placed> placed_trees, placed_cover;
    std::vector<Trunk> trunks;
    std::vector<Trunk> rocks;  // the page's rock-class cover instances (path cameras)
    uint64_t last_used = 0;
    uint64_t bytes() const {
      return (placed_trees.capacity() + placed_cover.capacity()) * sizeof(Placed) +
             (trunks.capacity() + rocks.capacity()) * sizeof(Trunk);
    }
  };

  scene::SceneIndex index;
  fs::path index_file, dir;
  scene::LodSettings lod;
  StreamLimits limits;
  std::vector<std::vector<uint32_t>> model_lods;  // mesh slot per model LOD
  std::vector<int64_t> model_far;                 // per model: its crown impostor's slot, or -1
  std::vector<bool> far_slot;                     // per slot: a crown impostor (built, not read)
  std::vector<MeshBounds> model_box;              // trees: coarsest LOD's local box; rocks: LOD 0's
  std::vector<MeshBounds> cull_box;               // a box holding every LOD (frustum culling)
  std::vector<bool> rock_model;                   // per model: ground cover of class rock
  std::vector<int64_t> tile_mesh;                 // per node: mesh slot or -1
  int64_t apron_mesh = -1;                        // ground beyond the edge (terrain_apron.h)
  std::vector<bool> pinned;                       // per slot: held in RenderScene::meshes
  std::vector<RenderMesh> store;                  // per slot: streamed mesh data
  std::vector<uint32_t> handed;                   // slots whose CPU data the frame may drop
  // adopt() runs on the thread that reads the next batch while the renderer uploads this one
  // (GpuScene::draw): handed and the mesh count are shared, the slots are not
  std::mutex adopt_mutex;
  std::vector<ResidentPage> pages;
  uint64_t frame = 1, page_bytes = 0, pages_resident = 0;
  StreamStats stats;
  // Instances per (parts << 32 | mesh slot): a mesh drawn whole and in parts is two buckets.
  std::map<uint64_t, std::vector<InstanceRecord>> buckets;

  // ---- pages

  // What reading page k adds to its resident page: the trees (with trunks and rocks) when
  // `trees`, the cover when `with_cover`. A function of the page file alone, so that pages
  // are read in parallel (read_pages).
  struct PageParts {
    bool trees = false, cover = false;
    std::vector<Placed> placed_trees, placed_cover;
    std::vector<Trunk> trunks, rocks;
  };
  PageParts read_parts(uint32_t k, bool trees, bool with_cover) const {
    PageParts out;
    scene::Page p = scene::read_page(index, index_file, k);
    if (trees) {
      out.placed_trees.reserve(p.trees.size());
      out.trunks.reserve(p.trees.size());
      for (const scene::TreeInstance& t : p.trees) {
        glm::dmat4 m = glm::translate(glm::dmat4(1), t.position) * glm::mat4_cast(t.rotation) *
                       glm::scale(glm::dmat4(1), glm::dvec3(t.scale));
        out.placed_trees.push_back({glm::mat4(m), t.plant_id, t.model});
        out.trunks.push_back({glm::vec3(t.position), trunk_radius(t.height), t.height});
      }
      for (const scene::CoverInstance& c : p.cover)
        if (c.model < rock_model.size() && rock_model[c.model]) out.rocks.push_back(rock_cylinder(c));
      out.trees = true;
    }
    if (with_cover) {
      out.placed_cover.reserve(p.cover.size());
      for (const scene::CoverInstance& c : p.cover) {
        glm::quat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
        glm::mat4 m = glm::translate(glm::mat4(1), c.position) * glm::mat4_cast(q) * glm::scale(glm::mat4(1), c.scale);
        out.placed_cover.push_back({m, kCoverIdBase + std::min(c.id, kNoInstance - 1 - kCoverIdBase), c.model});
      }
      out.cover = true;
    }
    return out;
  }
  bool holds(uint32_t k, bool with_cover) const { return pages[k].trees && (pages[k].cover || !with_cover); }
  void adopt_page(uint32_t k, PageParts&& parts) {
    ResidentPage& rp = pages[k];
    const bool fresh = !rp.trees && !rp.cover;
    page_bytes -= rp.bytes();
    if (parts.trees) {
      rp.placed_trees = std::move(parts.placed_trees);
      rp.trunks = std::move(parts.trunks);
      rp.rocks = std::move(parts.rocks);
      rp.trees = true;
    }
    if (parts.cover) rp.placed_cover = std::move(parts.placed_cover), rp.cover = true;
    page_bytes += rp.bytes();
    if (fresh) ++pages_resident;
    ++stats.pages_loaded;
  }
  ResidentPage& page(uint32_t k, bool with_cover) {
    ResidentPage& rp = pages.at(k);
    rp.last_used = frame;
    if (!holds(k, with_cover)) adopt_page(k, read_parts(k, !rp.trees, with_cover));
    return rp;
  }
  // The pages of `nodes` (their cover too where `with_cover`) that are not resident, read in
  // parallel and adopted in page order: a random camera lands where none is, and reading
  // them one by one was most of its frames' culling time. page() then finds them.
  void read_pages(const std::vector<std::pair<uint32_t, bool>>& nodes) {
    std::map<uint32_t, bool> need;  // page → with cover
    for (const auto& [node, near] : nodes) {
      const scene::QuadNode& q = index.scene.nodes[node];
      const bool cover = near && q.cover_count > 0;  // for_each reads a page's cover only then
      if (q.tree_count == 0 && !cover) continue;
      for (uint32_t k : index.pages_of_node(node))
        if (!holds(k, cover)) need[k] = need[k] || cover;
    }
    if (need.size() < 2) return;  // page() reads a single one
    const std::vector<std::pair<uint32_t, bool>> list(need.begin(), need.end());
    std::vector<PageParts> parts(list.size());
    tbb::parallel_for(size_t{0}, list.size(), [&](size_t i) {
      parts[i] = read_parts(list[i].first, !pages[list[i].first].trees, list[i].second);
    });
    for (size_t i = 0; i < list.size(); ++i) adopt_page(list[i].first, std::move(parts[i]));
  }

  // A rock-class cover instance as a vertical cylinder around its world box.
  Trunk rock_cylinder(const scene::CoverInstance& c) const {
    glm::quat q(c.rotation.w, c.rotation.x, c.rotation.y, c.rotation.z);
    glm::mat4 m = glm::translate(glm::mat4(1), c.position) * glm::mat4_cast(q) * glm::scale(glm::mat4(1), c.scale);
    const MeshBounds& b = model_box[c.model];
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    glm::vec3 corners[8];
    for (int k = 0; k < 8; ++k) {
      glm::vec3 l((k & 1) ? b.max.x : b.min.x, (k & 2) ? b.max.y : b.min.y, (k & 4) ? b.max.z : b.min.z);
      corners[k] = glm::vec3(m * glm::vec4(l, 1));
      lo = glm::min(lo, corners[k]), hi = glm::max(hi, corners[k]);
    }
    const glm::vec3 centre = (lo + hi) * 0.5f;
    float reach = 0;
    for (const glm::vec3& p : corners) reach = std::max(reach, std::hypot(p.x - centre.x, p.z - centre.z));
    return {glm::vec3(centre.x, lo.y, centre.z), reach, hi.y - lo.y};
  }

  // First instance index of page k's node (its instances are [first, first + count) of the
  // scene's Z-order).
  uint32_t page_first_tree(uint32_t k) const { return index.scene.nodes[index.pages[k].node].first_tree; }
  uint32_t page_first_cover(uint32_t k) const { return index.scene.nodes[index.pages[k].node].first_cover; }

  // Calls f(placed) for every tree (or cover instance) of `node`.
  template <class F> void for_each(uint32_t node, bool cover, F&& f) {
    const scene::QuadNode& q = index.scene.nodes[node];
    if ((cover ? q.cover_count : q.tree_count) == 0) return;
    for (uint32_t k : index.pages_of_node(node)) {
      ResidentPage& rp = page(k, cover);
      const std::vector<Placed>& list = cover ? rp.placed_cover : rp.placed_trees;
      const uint32_t base = cover ? page_first_cover(k) : page_first_tree(k);
      const uint32_t first = cover ? q.first_cover : q.first_tree;
      const uint32_t count = cover ? q.cover_count : q.tree_count;
      // the node's range within the page (a node above the page level spans whole pages)
      const uint32_t lo = std::max(first, base), hi = std::min<uint64_t>(first + uint64_t{count}, base + list.size());
      for (uint32_t g = lo; g < hi; ++g) f(list[g - base]);
    }
  }

  void evict(uint64_t budget_bytes) {
    const uint64_t max_pages = static_cast<uint64_t>(std::max(1, limits.max_resident_pages));
    if (pages_resident <= max_pages && page_bytes <= budget_bytes) return;
    std::vector<uint32_t> order;
    for (uint32_t k = 0; k < pages.size(); ++k)
      if ((pages[k].trees || pages[k].cover) && pages[k].last_used != frame) order.push_back(k);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return pages[a].last_used < pages[b].last_used; });
    for (uint32_t k : order) {
      if (pages_resident <= max_pages && page_bytes <= budget_bytes) break;
      page_bytes -= pages[k].bytes();
      pages[k] = ResidentPage{};
      --pages_resident;
      ++stats.pages_evicted;
    }
  }

  // ---- Visibility

  // Reads the files of `slots` in parallel (the decoders and tangent derivation are the cost
  // of a frame that meets new models), then resolves their materials in slot order.
  void prefetch(const RenderScene& scene, const std::vector<uint32_t>& slots) override {
    std::vector<uint32_t> unread;
    for (uint32_t s : slots)
      if (!pinned.at(s) && store.at(s).mesh.primitives.empty() &&
          std::find(unread.begin(), unread.end(), s) == unread.end())
        unread.push_back(s);
    if (unread.size() < 2) return;  // mesh() reads a single one
    std::vector<Mesh> read(unread.size());
    tbb::parallel_for(size_t{0}, unread.size(), [&](size_t k) { read[k] = read_slot(scene, unread[k]); });
    for (size_t k = 0; k < unread.size(); ++k) adopt(scene, unread[k], std::move(read[k]));
  }

  const RenderMesh& mesh(const RenderScene& scene, uint32_t slot) override {
    if (pinned.at(slot)) return scene.meshes.at(slot);
    if (store.at(slot).mesh.primitives.empty()) adopt(scene, slot, read_slot(scene, slot));
    return store[slot];
  }

  // The mesh of a slot: its file, or for a crown impostor the one built from the file of the
  // model's coarsest LOD (its slot's name without the suffix); foliage is what the renderer
  // alpha-tests. Deterministic: a function of the file alone.
  Mesh read_slot(const RenderScene& scene, uint32_t slot) const {
    const std::string& name = scene.meshes[slot].mesh.name;
    if (!far_slot.at(slot)) return read_mesh_glb(dir / name);
    const std::string file = name.substr(0, name.size() - scene::kFarLodSuffix.size());
    Mesh far = scene::tree_far_lod(read_mesh_glb(dir / file), [&](const MeshPrimitive& p) {
      return material_for_slot(p, file).alpha_mask;
    });
    // A smooth envelope shades like a ball. Crowns are clumps: each crown vertex's normal is
    // tilted by up to ~35° in a direction fixed by its index, so that the light breaks up
    // across the crown as it does across clumps of leaves.
    for (MeshPrimitive& p : far.primitives) {
      if (!scene::is_far_lod_slot(p.material) || !material_for_slot(p, file).alpha_mask) continue;
      for (size_t k = 0; k < p.normals.size(); ++k) {
        const uint64_t h = hash64("render.far_lod.clump." + std::to_string(k));
        const glm::vec3 tilt(static_cast<float>(h & 0xffff), static_cast<float>((h >> 16) & 0xffff),
                             static_cast<float>((h >> 32) & 0xffff));
        p.normals[k] = glm::normalize(p.normals[k] + 0.7f * (tilt / 65535.0f - 0.5f));
      }
    }
    log::debug("crown impostor of ", file, ": ", far.triangle_count(), " triangles");
    return far;
  }

  // A mesh file read for `slot`: named, its materials resolved, handed out until the frame ends.
  void adopt(const RenderScene& scene, uint32_t slot, Mesh mesh) {
    RenderMesh& rm = store[slot];
    rm.mesh = std::move(mesh);
    rm.mesh.name = scene.meshes[slot].mesh.name;
    rm.species = scene.meshes[slot].species;
    rm.layers.clear();
    scene.resolve_mesh(rm);
    const std::lock_guard<std::mutex> lock(adopt_mutex);
    handed.push_back(slot);
    ++stats.meshes_loaded;
  }

  void uploaded(uint32_t slot) override {
    if (!pinned.at(slot)) store.at(slot) = RenderMesh{};
  }

  void end_frame(uint64_t budget_bytes) override {
    for (uint32_t slot : handed) store[slot] = RenderMesh{};
    handed.clear();
    stats.pages_used_last_frame = static_cast<uint64_t>(
        std::count_if(pages.begin(), pages.end(), [&](const ResidentPage& p) { return p.last_used == frame; }));
    evict(budget_bytes);
#ifdef __GLIBC__
    // Decoded meshes and pages are freed on the threads that read them, into per-thread heaps
    // that the next frames' reads reuse. Giving those pages back after every frame made each
    // frame fault them in again (29 % of the page faults and 0.7 s of system time in 8 frames
    // of the 1 km² random shot); they are given back once the heaps hold more than
    // kHeapSlackBytes free, so the process never keeps more than that above what it uses.
    if (mallinfo2().fordblks > kHeapSlackBytes) malloc_trim(0);
#endif
    ++frame;
  }

  uint64_t resident_bytes() const override { return page_bytes; }

  void add(uint32_t mesh, const glm::mat4& m, uint32_t id, DrawParts parts = DrawParts::kAll) {
    buckets[uint64_t{static_cast<uint32_t>(parts)} << 32 | mesh].push_back({m, id, {0, 0, 0}});
  }
  static void append(uint64_t key, const std::vector<InstanceRecord>& list, DrawList& out) {
    out.draws.push_back({static_cast<uint32_t>(key), static_cast<uint32_t>(out.instances.size()),
                         static_cast<uint32_t>(list.size()), static_cast<DrawParts>(key >> 32)});
    out.instances.insert(out.instances.end(), list.begin(), list.end());
  }

  void add_leaf_tiles(int level, int i, int j) {
    const int depth = index.scene.depth;
    const int span = 1 << (depth - level);
    for (int jj = j * span; jj < (j + 1) * span; ++jj)
      for (int ii = i * span; ii < (i + 1) * span; ++ii) {
        int64_t node = scene::Scene::index(depth, ii, jj);
        if (node >= 0 && node < static_cast<int64_t>(tile_mesh.size()) && tile_mesh[node] >= 0)
          add(static_cast<uint32_t>(tile_mesh[node]), glm::mat4(1), kTerrainIdBase + static_cast<uint32_t>(node));
      }
  }

  // Buckets → draws: front to back, within a mesh by instance distance, meshes by their
  // nearest instance, so that near trees and cover fill the depth buffer first and the depth
  // test rejects what they hide before it is shaded (alpha-tested cards overdraw heavily on
  // llvmpipe). Ties keep the scene order (slots are fixed by the index): the same camera
  // gives the same draws whatever is resident.
  void flush(const glm::vec3& eye, DrawList& out) {
    auto dist2 = [&](const InstanceRecord& r) {
      glm::vec3 d = glm::vec3(r.world_from_object[3]) - eye;
      return glm::dot(d, d);
    };
    std::vector<std::pair<float, uint64_t>> order;
    for (auto& [key, list] : buckets) {
      if (list.empty()) continue;
      std::stable_sort(list.begin(), list.end(),
                       [&](const InstanceRecord& a, const InstanceRecord& b) { return dist2(a) < dist2(b); });
      order.emplace_back(dist2(list.front()), key);
    }
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [d, key] : order) append(key, buckets[key], out);
  }

  void select(const RenderScene&, const CameraView& view, const RenderSettings& s, DrawList& out) override {
    out.clear();
    for (auto& [key, list] : buckets) list.clear();
    // the scene library's frustum uses OpenGL clip conventions: give it a standard projection
    glm::dmat4 proj = glm::perspective(glm::radians(view.pose.fov), double(view.width) / view.height,
                                       view.near, view.far);
    scene::Frustum frustum = scene::Frustum::from_matrix(proj * view.camera_from_world);
    const glm::dvec3 eye = view.pose.position;
    const scene::Scene& sc = index.scene;
    // Instances, too, by their own spheres: a node at the frustum's side holds many outside
    // it, and llvmpipe transforms every vertex it is given (1 km² views: a third fewer
    // triangles, though the geometry pass is bound by its fragments). A tree's sphere is its
    // coarsest LOD's, which holds its finer LODs (a mesh stage contract that the quadtree's
    // node bounds rely on too: mesh_test checks it); a cover model's holds all of its LODs.
    auto culled = [&](uint32_t model, const glm::mat4& m) {
      return lod.frustum_culling && frustum.outside(placed_sphere(cull_box[model], m));
    };
    const std::vector<scene::SelectedNode> selected = scene::select_nodes(sc, eye, lod, &frustum);
    {
      std::vector<std::pair<uint32_t, bool>> nodes;
      for (const scene::SelectedNode& sn : selected)
        nodes.emplace_back(sn.node, square_distance(sc, sn.node, eye) <= s.cover_distance);
      read_pages(nodes);
    }
    for (const scene::SelectedNode& sn : selected) {
      // Terrain LOD: the node's own tile, which the terrain stage meshes at the same vertex
      // count at every level (skirts hide the cracks between levels); leaf tiles only where
      // a node has none.
      if (sn.node < tile_mesh.size() && tile_mesh[sn.node] >= 0) {
        add(static_cast<uint32_t>(tile_mesh[sn.node]), glm::mat4(1), kTerrainIdBase + sn.node);
      } else {
        int level, i, j;
        scene::Scene::key(sn.node, level, i, j);
        add_leaf_tiles(level, i, j);
      }
      for_each(sn.node, false, [&](const Placed& p) {
        const auto& lods = model_lods[p.model];
        if (culled(p.model, p.world_from_object)) return;
        // the node's LOD, at least LOD 1 beyond render.lod_distance and LOD 2 beyond
        // render.far_lod_distance (the quality preset)
        glm::dvec3 c(p.world_from_object[3]);
        size_t l = static_cast<size_t>(sn.lod);
        const double dist = glm::length(c - eye);
        if (dist > s.lod_distance) l = std::max<size_t>(l, 1);
        if (dist > s.far_lod_distance) l = std::max<size_t>(l, 2);
        if (dist > s.impostor_distance && model_far[p.model] >= 0) {
          add(static_cast<uint32_t>(model_far[p.model]), p.world_from_object, p.id);
          return;
        }
        add(lods[std::min(l, lods.size() - 1)], p.world_from_object, p.id);
      });
      // Cover fades out by render.cover_distance from the camera; a node whose square is
      // farther has none to draw, and its pages need not hold their cover.
      if (square_distance(sc, sn.node, eye) > s.cover_distance) continue;
      for_each(sn.node, true, [&](const Placed& p) {
        glm::dvec3 c(p.world_from_object[3]);
        const double dist = glm::length(c - eye);
        const float fade = cover_fade(dist, s.cover_distance);
        if (fade <= 0) return;
        // billboards switch to their low LOD (two upright boards) beyond render.lod_distance,
        // as trees do (the low preset: everywhere); single-LOD kinds keep their one mesh
        const auto& lods = model_lods[p.model];
        const glm::mat4 placed = fade < 1 ? p.world_from_object * glm::scale(glm::mat4(1), glm::vec3(fade))
                                          : p.world_from_object;
        if (culled(p.model, placed)) return;
        add(lods[std::min<size_t>(dist > s.lod_distance ? 1 : 0, lods.size() - 1)], placed, p.id);
      });
    }
    flush(glm::vec3(eye), out);
    // The apron last: it lies behind everything else, where the depth test rejects most of it.
    if (apron_mesh >= 0) {
      out.draws.push_back({static_cast<uint32_t>(apron_mesh), static_cast<uint32_t>(out.instances.size()), 1});
      out.instances.push_back({glm::mat4(1), kTerrainApronId, {0, 0, 0}});
    }
  }

  // Shadow casters: trees of the leaves whose bounds meet the light volume and may shade the
  // cascade's receivers (ShadowCascade::may_shade), each tested by its own sphere (its
  // model's coarsest-LOD box), and the terrain tiles one level above the leaves (a quarter of
  // the leaves' triangles, finer than the cascades' texels over most terrains). Order: by parts
  // and mesh slot, then scene order (deterministic).
  void select_casters(const RenderScene&, const ShadowCascade& cascade, int lod_index,
                      DrawList& out) override {
    out.clear();
    for (auto& [key, list] : buckets) list.clear();
    const scene::Frustum volume = scene::Frustum::from_matrix(cascade.cull_from_world);
    auto culled = [&](const scene::Sphere& s) {
      return volume.outside(s) || !cascade.may_shade(s.centre, s.radius);
    };
    // Trees at their coarsest LOD cast with their foliage and impostor trunk (DrawParts), in
    // every cascade redrawn as the camera moves; a scene-sized map is drawn once, whole.
    const bool thin_bark = !cascade.fits_scene;
    const scene::Scene& sc = index.scene;
    const int tile_level = std::max(0, sc.depth - 1);
    // the leaves whose bounds meet the volume (their pages read together, read_pages), then
    // their trees in the same order
    std::vector<uint32_t> leaves;
    auto visit = [&](auto&& self, uint32_t node, int level) -> void {
      const auto spheres = scene::node_spheres(sc, node);
      if (culled(spheres[0]) && culled(spheres[1])) return;
      if (level == tile_level && tile_mesh[node] >= 0)
        add(static_cast<uint32_t>(tile_mesh[node]), glm::mat4(1), kTerrainIdBase + node);
      if (level == sc.depth) {
        leaves.push_back(node);
        return;
      }
      int l, i, j;
      scene::Scene::key(node, l, i, j);
      for (int c = 0; c < 4; ++c)
        self(self, static_cast<uint32_t>(scene::Scene::index(level + 1, 2 * i + (c & 1), 2 * j + (c >> 1))), level + 1);
    };
    visit(visit, 0, 0);
    {
      std::vector<std::pair<uint32_t, bool>> nodes;
      for (uint32_t node : leaves) nodes.emplace_back(node, false);
      read_pages(nodes);
    }
    for (uint32_t node : leaves) {
      for_each(node, false, [&](const Placed& p) {
        const glm::mat4& m = p.world_from_object;
        if (culled(placed_sphere(model_box[p.model], m))) return;
        const auto& lods = model_lods[p.model];
        const size_t l = std::min<size_t>(static_cast<size_t>(std::max(lod_index, 0)), lods.size() - 1);
        if (thin_bark && l + 1 == lods.size() && model_far[p.model] >= 0) {
          add(lods[l], m, p.id, DrawParts::kFoliage);
          add(static_cast<uint32_t>(model_far[p.model]), m, p.id, DrawParts::kImpostorTrunk);
        } else {
          add(lods[l], m, p.id);
        }
      });
    }
    for (auto& [key, list] : buckets)
      if (!list.empty()) append(key, list, out);
  }

  // ---- TrunkQuery

  void trunks_near(double x, double z, double radius, std::vector<Trunk>& out) override {
    const scene::Scene& sc = index.scene;
    const int level = index.page_level;
    const double w = sc.node_width(level), half = sc.width / 2, r = radius + kMaxTrunkRadius;
    const int side = 1 << level;
    const int i0 = std::clamp(static_cast<int>(std::floor((x - r + half) / w)), 0, side - 1);
    const int i1 = std::clamp(static_cast<int>(std::floor((x + r + half) / w)), 0, side - 1);
    const int j0 = std::clamp(static_cast<int>(std::floor((z - r + half) / w)), 0, side - 1);
    const int j1 = std::clamp(static_cast<int>(std::floor((z + r + half) / w)), 0, side - 1);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const uint32_t node = static_cast<uint32_t>(scene::Scene::index(level, i, j));
        if (sc.nodes[node].tree_count == 0) continue;
        for (uint32_t k : index.pages_of_node(node))
          for (const Trunk& t : page(k, false).trunks) {
            const double dx = x - t.base.x, dz = z - t.base.z, d = radius + t.radius;
            if (dx * dx + dz * dz < d * d) out.push_back(t);
          }
      }
  }

  // Rocks can be any size: the pages are those whose node's box (every instance's bounds)
  // comes within `radius`, found down the quadtree from the root.
  void rocks_near(double x, double z, double radius, std::vector<Trunk>& out) override {
    if (std::none_of(rock_model.begin(), rock_model.end(), [](bool b) { return b; })) return;
    const scene::Scene& sc = index.scene;
    auto visit = [&](auto&& self, int level, int i, int j) -> void {
      const uint32_t node = static_cast<uint32_t>(scene::Scene::index(level, i, j));
      const scene::QuadNode& q = sc.nodes[node];
      if (q.cover_count == 0 || q.bounds.empty()) return;
      const double dx = std::max({q.bounds.min.x - x, 0.0, x - q.bounds.max.x});
      const double dz = std::max({q.bounds.min.z - z, 0.0, z - q.bounds.max.z});
      if (dx * dx + dz * dz > radius * radius) return;
      if (level < index.page_level) {
        for (int c = 0; c < 4; ++c) self(self, level + 1, 2 * i + (c & 1), 2 * j + (c >> 1));
        return;
      }
      for (uint32_t k : index.pages_of_node(node))
        for (const Trunk& t : page(k, false).rocks) {
          const double ex = x - t.base.x, ez = z - t.base.z, d = radius + t.radius;
          if (ex * ex + ez * ez < d * d) out.push_back(t);
        }
    };
    visit(visit, 0, 0, 0);
  }
};

// Ground heights for cameras and the apron from the index's grid (version 2).
Heightfield ground_from_index(const scene::SceneIndex& idx) {
  Heightfield g;
  const int n = idx.ground_side;
  if (n < 2 || idx.ground.size() != static_cast<size_t>(n) * n) return g;
  g.x0 = g.z0 = -idx.scene.width / 2;
  g.dx = g.dz = idx.scene.width / (n - 1);
  g.nx = g.nz = n;
  g.heights = idx.ground;
  return g;
}

// Version 1 scenes carry no ground grid: the leaf tiles' vertices binned on a 256² grid.
Heightfield ground_from_tiles(const scene::Scene& sc, const fs::path& dir) {
  const int n = 256;
  const double half = sc.width / 2, cell = sc.width / (n - 1);
  std::vector<double> sum(static_cast<size_t>(n) * n, 0);
  std::vector<int> count(sum.size(), 0);
  const int64_t first_leaf = scene::Scene::node_count(sc.depth - 1);
  for (size_t node = static_cast<size_t>(sc.depth > 0 ? first_leaf : 0); node < sc.nodes.size(); ++node) {
    if (sc.nodes[node].tile.empty()) continue;
    const Mesh tile = read_mesh_glb(dir / sc.nodes[node].tile);
    for (const MeshPrimitive& p : tile.primitives)
      for (const glm::vec3& v : p.positions) {
        int i = std::clamp(static_cast<int>(std::lround((v.x + half) / cell)), 0, n - 1);
        int k = std::clamp(static_cast<int>(std::lround((v.z + half) / cell)), 0, n - 1);
        sum[static_cast<size_t>(k) * n + i] += v.y, ++count[static_cast<size_t>(k) * n + i];
      }
  }
  Heightfield g;
  if (std::none_of(count.begin(), count.end(), [](int c) { return c > 0; })) return g;
  for (int pass = 0; pass < n; ++pass) {  // fill empty cells from their neighbours
    bool missing = false;
    for (int k = 0; k < n; ++k)
      for (int i = 0; i < n; ++i) {
        size_t c = static_cast<size_t>(k) * n + i;
        if (count[c] > 0) continue;
        missing = true;
        for (auto [di, dk] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
          int ii = i + di, kk = k + dk;
          if (ii < 0 || kk < 0 || ii >= n || kk >= n) continue;
          size_t d = static_cast<size_t>(kk) * n + ii;
          if (count[d] > 0) { sum[c] = sum[d] / count[d], count[c] = -1; break; }
        }
      }
    for (auto& c : count) c = c < 0 ? 1 : c;
    if (!missing) break;
  }
  g.x0 = g.z0 = -half;
  g.dx = g.dz = cell;
  g.nx = g.nz = n;
  g.heights.resize(sum.size());
  for (size_t c = 0; c < sum.size(); ++c) g.heights[c] = static_cast<float>(count[c] ? sum[c] / count[c] : 0);
  return g;
}

MeshBounds box_of(const Mesh& m) {
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (const MeshPrimitive& p : m.primitives)
    for (const glm::vec3& v : p.positions) lo = glm::min(lo, v), hi = glm::max(hi, v);
  if (lo.x > hi.x) lo = hi = glm::vec3(0);
  return {lo, hi};
}

}  // namespace

LoadedScene load_scene_file(const fs::path& file, const QuadtreeParams& quadtree, double apron,
                            const StreamLimits& limits) {
  auto vis = std::make_unique<PagedVisibility>();
  PagedVisibility& v = *vis;
  const auto t_start = std::chrono::steady_clock::now();
  auto elapsed_ms = [&] {
    return static_cast<long>(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count());
  };
  v.index = scene::read_scene_index(file);
  log::debug("scene index read: ", elapsed_ms(), " ms");
  v.index_file = file;
  v.dir = file.parent_path();
  v.lod.threshold = quadtree.threshold;
  v.lod.frustum_culling = quadtree.frustum_culling;
  v.limits = limits;
  const scene::Scene& sc = v.index.scene;
  LoadedScene out;
  RenderScene& rs = out.scene;
  rs.name = file.filename().string();
  rs.streamed = true;

  // Mesh slots, fixed by the index: every model LOD, then every node's tile, then the apron.
  auto slot = [&](const std::string& rel, const std::string& species) {
    RenderMesh rm;
    rm.mesh.name = rel;
    rm.species = species;
    rs.meshes.push_back(std::move(rm));
    return static_cast<uint32_t>(rs.meshes.size() - 1);
  };
  v.model_box.resize(sc.models.size());
  v.cull_box.resize(sc.models.size());
  for (size_t m = 0; m < sc.models.size(); ++m) {
    const scene::PooledModel& pm = sc.models[m];
    std::vector<uint32_t> lods;
    for (const std::string& l : pm.lods) lods.push_back(slot(l, pm.kind == scene::ModelKind::kTree ? pm.species : ""));
    v.model_lods.push_back(lods);
  }
  v.tile_mesh.assign(sc.nodes.size(), -1);
  for (size_t n = 0; n < sc.nodes.size(); ++n)
    if (!sc.nodes[n].tile.empty()) v.tile_mesh[n] = slot(sc.nodes[n].tile, "");
  // Crown impostors: one slot per tree model after the index's meshes and tiles
  v.model_far.assign(sc.models.size(), -1);
  for (size_t m = 0; m < sc.models.size(); ++m) {
    const scene::PooledModel& pm = sc.models[m];
    if (pm.kind == scene::ModelKind::kTree && !pm.lods.empty())
      v.model_far[m] = slot(pm.lods.back() + std::string(scene::kFarLodSuffix), pm.species);
  }
  v.pinned.assign(rs.meshes.size(), false);
  v.far_slot.assign(rs.meshes.size(), false);
  for (int64_t f : v.model_far)
    if (f >= 0) v.far_slot[static_cast<size_t>(f)] = true;

  // Ground-cover models are few and small, and the ground tint needs their textures: held.
  // Trees: the coarsest LOD's box, for culling shadow casters, then released. Rocks (a cover
  // model with a rock-class material: the imported models): LOD 0's box, for path cameras.
  std::vector<DrawBatch> cover_batches(sc.models.size());
  v.rock_model.assign(sc.models.size(), false);
  for (size_t m = 0; m < sc.models.size(); ++m) {
    const scene::PooledModel& pm = sc.models[m];
    if (pm.kind == scene::ModelKind::kGroundCover) {
      for (size_t l = 0; l < pm.lods.size(); ++l) {
        const uint32_t s = v.model_lods[m][l];
        rs.meshes[s].mesh = read_mesh_glb(v.dir / pm.lods[l]);
        rs.meshes[s].mesh.name = pm.lods[l];
        v.pinned[s] = true;
      }
      if (!pm.lods.empty()) {
        const RenderMesh& lod0 = rs.meshes[v.model_lods[m][0]];
        for (const MeshPrimitive& p : lod0.mesh.primitives)
          if (material_for_slot(p, lod0.mesh.name).cls == SemanticClass::kRock) v.rock_model[m] = true;
        // frustum culling: the box of all its LODs
        MeshBounds all = box_of(lod0.mesh);
        for (size_t l = 1; l < pm.lods.size(); ++l) {
          const MeshBounds b = box_of(rs.meshes[v.model_lods[m][l]].mesh);
          all.min = glm::min(all.min, b.min), all.max = glm::max(all.max, b.max);
        }
        v.cull_box[m] = all;
        if (v.rock_model[m]) v.model_box[m] = box_of(lod0.mesh);
      }
      cover_batches[m].kind = BatchKind::kCover;
      cover_batches[m].lods = v.model_lods[m];
      cover_batches[m].casts_shadow = false;
    } else {
      v.model_box[m] = v.cull_box[m] = box_of(read_mesh_glb(v.dir / pm.lods.back()));
    }
  }
  log::debug("ground cover and tree model boxes read: ", elapsed_ms(), " ms");
  v.pages.resize(v.index.pages.size());
  // The weights of the cover's mean colour (the ground tint): the instances of the page at
  // the terrain's centre, a sample that the densities make representative (the whole scene
  // for a version-1 file, which is one page).
  if (!v.index.pages.empty()) {
    const int side = 1 << v.index.page_level;
    const uint32_t centre = static_cast<uint32_t>(scene::Scene::index(v.index.page_level, side / 2, side / 2));
    for (uint32_t k : v.index.pages_of_node(centre)) {
      for (const auto& p : v.page(k, true).placed_cover) ++cover_batches[p.model].streamed_instances;
    }
  }
  for (auto& b : cover_batches)
    if (b.streamed_instances > 0) rs.batches.push_back(std::move(b));

  // Ground: the index's grid, or (version 1, or an index written without one) the leaf tiles'.
  rs.ground = ground_from_index(v.index);
  if (rs.ground.nx < 2) rs.ground = ground_from_tiles(sc, v.dir);
  // the apron continues the tiles' texture mapping, which is one linear map at every level:
  // any tile gives it (the root's when it has one)
  auto any_tile = std::find_if(sc.nodes.begin(), sc.nodes.end(), [](const scene::QuadNode& q) { return !q.tile.empty(); });
  if (apron > 0 && rs.ground.nx >= 2 && any_tile != sc.nodes.end()) {
    const Mesh root = read_mesh_glb(v.dir / any_tile->tile);
    RenderMesh rm;
    rm.mesh = make_terrain_apron(rs.ground, ground_uv_of(root.primitives.at(0)), apron);
    rm.mesh.name = "terrain-apron";
    rs.meshes.push_back(std::move(rm));
    v.pinned.push_back(true);
    v.far_slot.push_back(false);
    v.apron_mesh = static_cast<int64_t>(rs.meshes.size() - 1);
  }
  v.store.resize(rs.meshes.size());

  // The scene box: the root's bounds (terrain ∪ every instance).
  const scene::Aabb& root = sc.nodes.at(0).bounds;
  if (!root.empty()) rs.bounds_min = glm::vec3(root.min), rs.bounds_max = glm::vec3(root.max);
  {
    Hasher h;
    h.add("sylva-render-streamed-1");
    h.add(std::to_string(v.index.checksum));
    if (!v.index.paged) {
      // a version-1 file names its meshes without their hashes: hash their bytes
      for (const scene::PooledModel& pm : sc.models)
        for (const std::string& l : pm.lods) h.add(hash_file(v.dir / l));
      for (const scene::QuadNode& q : sc.nodes)
        if (!q.tile.empty()) h.add(hash_file(v.dir / q.tile));
    }
    h.add(std::to_string(apron));
    rs.source_hash = h.finish();
  }
  rs.finalize();
  log::info("scene ", file.string(), ": ", v.index.paged ? "paged, " : "version 1 (one page), ",
            v.index.pages.size(), " pages at level ", v.index.page_level, ", ", rs.meshes.size(),
            " mesh slots, ", v.index.paged ? v.index.trees_total : sc.trees.size(), " trees, ",
            v.index.paged ? v.index.cover_total : sc.cover.size(), " ground-cover instances, depth ", sc.depth);
  out.visibility = std::move(vis);
  out.scene.trunk_query = static_cast<PagedVisibility*>(out.visibility.get());
  return out;
}

StreamStats stream_stats(const Visibility* visibility) {
  const auto* v = dynamic_cast<const PagedVisibility*>(visibility);
  if (!v) return {};
  StreamStats s = v->stats;
  s.pages_resident = v->pages_resident;
  s.resident_bytes = v->page_bytes;
  return s;
}

}  // namespace sylva::render
