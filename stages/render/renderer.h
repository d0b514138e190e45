#pragma once
// The deferred renderer (seed paper §4, forestgenerator.md §7), per frame:
//   visibility  frustum culling + LOD selection on the CPU (Visibility, replaceable by the
//               quadtree's selection through the scene library)
//   shadow      cascaded shadow maps around the camera (fit_cascades): 1-4 orthographic
//               depth layers covering view depths [near, shadow_distance], each re-rendered
//               only when its snapped light box moves or its receivers leave what the map
//               was drawn for (ShadowCascade::serves)
//   geometry    instanced pooled meshes into float G-buffers + a 32-bit float depth buffer
//   ssao        (render.ssao) normal-oriented hemisphere kernel (<= 128 samples, uniform
//               block), 4×4 noise rotation, box blur → L_ao in the ambient term α·L_ao·c_d
//   lighting    Blinn-Phong sun + ambient + 3×3 PCF shadows; HDRI sky on empty pixels;
//               leaf translucency (render.translucency) β·√(3/2π)·τ·c_t·c_S·(1 − s), τ from
//               the HL2 basis in the geometry pass (G-buffer shading-normal alpha)
//   scattering  (render.scattering) Mitchell's radial blur of the sky-only occlusion towards
//               the projected sun, per-sample clamp to s_max; skipped when the sun is behind
//               the camera (clip w <= 0)
//   post        exposure tone mapping 1 - exp(-E c) and gamma for the preview
//   readback    colour, depth, normals, class, instance id into a FrameImage
// Every GL object is created in the constructor and deleted in the destructor; render()
// creates none. A GlContext must be current on the calling thread for the lifetime of a
// Renderer. Not thread-safe.

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>

#include "pipeline/recipe/render_params.h"
#include "stages/render/camera.h"
#include "stages/render/environment.h"
#include "stages/render/render_scene.h"

namespace sylva::render {

// Size of the SSAO kernel buffer (a std140 uniform block of vec4): kernels up to this size.
inline constexpr int kMaxSsaoKernel = 128;
inline constexpr int kMaxScatterSamples = 1024;

// The SSAO kernel as uploaded: kMaxSsaoKernel vec4 (xyz, w = 0), the first `kernel_size`
// used: hemisphere (z >= 0) directions of length U[0,1) x lerp(0.1, 1, (i/n)^2), from a
// RandomStream keyed by the kernel size (deterministic, thread-independent).
std::vector<glm::vec4> make_ssao_kernel(int kernel_size);

// Ground cover within the last fifth of render.cover_distance shrinks smoothly to nothing
// (a scale factor for the instance) instead of vanishing at the distance (popping).
float cover_fade(double distance, double cover_distance);

// RenderParams with the quality preset applied (fields that were 0 take the preset value).
struct RenderSettings {
  int width = 1400, height = 780;
  double fov = 45, near = 0.1, far = 300;
  int shadow_map_size = 2048;  // texels per side of each cascade (low 1024, high 2048); 0: none
  int shadow_lod = 0;          // LOD drawn into the first cascade (high 0, low 1)
  double shadow_bias = 0.0015;  // depth bias, a fraction of each cascade's light-box width
  int shadow_cascades = 3;      // 1..kMaxShadowCascades (low 2, high 3)
  double shadow_distance = 200;  // view depth (m) the cascades cover (low 120, high 200)
  double shadow_split_lambda = 0.9;   // split depths: 0 uniform ... 1 logarithmic
  double lod_distance = 30, cover_distance = 60;
  double far_lod_distance = 75;  // trees at LOD 2 beyond (low 40, high 75)
  double impostor_distance = 200;  // trees as crown impostors beyond (low 120, high 200)
  double cover_tint = 0.85;  // terrain beyond the drawn cover: share of the cover's colour
  double terrain_haze = 150;  // metres past the terrain's edge over which ground fades to sky
  double exposure = 0.6, gamma = 2.2, ambient = 0.4, specular_power = 16;
  glm::dvec3 sun_direction{0.25, 1, -0.25}, sun_colour{3.8, 3.3, 3.2};
  double sky_strength = 1;
  int sky_resolution = 512;
  bool normal_maps = true;       // low: off (the shading normal is the mesh normal)
  bool trilinear = true;         // low: bilinear filtering on the nearest mip level
  // lighting effects (issue 9); the presets are in RenderSettings::from
  bool ssao = true;
  int ssao_kernel = 32;  // <= kMaxSsaoKernel
  double ssao_radius = 0.5, ssao_bias = 0.025;
  int ssao_blur = 4;
  bool translucency = true;
  double translucency_factor = 0.1;
  bool scattering = true;
  int scatter_samples = 100;  // <= kMaxScatterSamples
  double scatter_density = 1.3, scatter_decay = 0.99, scatter_exposure = 0.0015,
         scatter_max_brightness = 100;
  bool sun_from_hdri = false;
  // streaming (render.memory_budget_mb): pages + meshes, CPU and GPU copies
  uint64_t memory_budget_bytes = uint64_t{1024} << 20;

  // Throws InputError naming the keys when constraints across fields fail (near < far).
  static RenderSettings from(const RenderParams& p);
};

// ---- cascaded shadow maps -------------------------------------------------------------
// The view depths [near, min(far, shadow_distance)] are split by the practical split scheme
// (Zhang et al. 2006, parallel-split shadow maps): z_i = λ·n·(D/n)^(i/N) + (1 − λ)·(n + (D − n)·i/N).
// Each slice of the view frustum is enclosed in its bounding sphere, so that a cascade's size
// (and texel) does not change when the camera turns, and the sphere's centre is snapped to the
// cascade's texel grid in light space, so that its texels do not crawl when the camera moves
// (Valient 2008, "Stable rendering of cascaded shadow maps", ShaderX6): to a cell of
// size / kCascadeCellShare texels, the box a little larger to hold the sphere anywhere in its
// cell, so that a camera walking a path keeps a box for many frames. Towards the sun each
// light box reaches the scene's top, so that casters outside the view still cast into it.
// The texel size depends on the field of view, the aspect, the splits and the map size only,
// never on the scene's size, except that a cascade whose sphere would hold the whole scene
// uses the scene's box (finer, and fixed: rendered once).
inline constexpr int kMaxShadowCascades = 4;
// The lighting pass blends a cascade into the next over this share of its depth range (so the
// next one's sphere also encloses that band), and fades shadows out over the last
// kShadowFade of shadow_distance.
inline constexpr double kCascadeBlend = 0.1;
inline constexpr double kShadowFade = 0.1;
// A box snaps to cells of map size / kCascadeCellShare texels (32 at 2048): its texels are
// 1.6 % larger than a texel-snapped box's; in the far cascade of the high preset a cell is
// ~2.6 m, which a walking camera (4 cm a frame) crosses in ~60 frames. When the camera has
// moved by at most a cell since a layer was drawn, the layer is drawn again for its receivers
// dilated by one cell more (ShadowCascade::slack), so that the next frames' receivers, a
// little moved or turned, still lie inside what it holds; a camera that jumps (random
// cameras) does not pay for that slack.
inline constexpr int kCascadeCellShare = 64;

struct ShadowCascade {
  double near = 0, far = 0;  // view depths (m, planar along the optical axis) it shadows
  double radius = 0;         // half side of the square light box (m)
  double texel = 0;          // world size of one texel (m) = 2 radius / shadow_map_size
  double depth_range = 0;    // depth of the light box along the sun (m)
  glm::dvec3 centre{0};      // centre of the light box (world, m)
  // The whole scene fits into this cascade's sphere: the light box is the scene's own (finer
  // texels, the same for every view, so its map is rendered once) instead of the sphere's.
  bool fits_scene = false;
  // World → light box: x, y in [-1, 1], depth 0 (towards the sun) .. 1 (glClipControl
  // ZERO_TO_ONE, depth test LESS); the same box in OpenGL clip conventions (-w <= x, y, z <= w)
  // for Visibility::select_casters.
  glm::dmat4 light_from_world{1}, cull_from_world{1};
  // The same snapped light box (the fit's texel grid stays put).
  bool same_box(const ShadowCascade& o) const { return light_from_world == o.light_from_world; }
  // Caster culling tighter than the light box (empty: every caster in the box). A caster
  // shades points away from the sun, so it matters only if that sweep meets the receivers
  // this cascade is read for: the view-frustum slice [near − blend band, far], dilated by
  // what a lookup reaches (normal offset 1.5 texels + PCF 1 texel + rounding, 4 texels in
  // all). Planes (world, unit normal, inside >= 0, the dilation in w) that separate such a
  // sweep from the slice: the edges of the slice's convex hull seen along the sun (normals
  // across the sun) and the slice's own faces that turn away from the sun (n·sun >= 0, so
  // the sweep only moves further out). Culling by them leaves every texel a receiver reads
  // as it was (the nearest caster on that texel's ray is kept), so the frame is unchanged.
  // The scene-sized box (fits_scene) keeps every caster: its map then serves every view.
  std::vector<glm::dvec4> caster_planes;
  // The texels those receivers read (x0, y0, x1, y1; x1, y1 exclusive): the hull's rectangle
  // dilated by the same reach; the shadow pass draws only these (the rest is never read).
  glm::ivec4 texel_rect{0};
  // A map drawn with slack (kCascadeCellShare) holds receivers up to `slack` metres beyond
  // these: more casters (may_shade) and texels (slack_rect, the rectangle dilated by a cell).
  // fit_cascades leaves slack 0; the renderer sets it to `cell` for a walking camera.
  glm::ivec4 slack_rect{0};
  double cell = 0;   // one cell of the box's snapping grid (m)
  double slack = 0;  // 0 or cell
  std::array<glm::dvec3, 8> corners{};  // the receivers' slice of the view frustum
  double reach = 0;                     // how far beyond it a lookup reaches (m)
  bool may_shade(const glm::dvec3& centre, double radius) const {
    for (const glm::dvec4& p : caster_planes)
      if (p.x * centre.x + p.y * centre.y + p.z * centre.z + p.w + slack < -radius) return false;
    return true;
  }
  // The texels the shadow pass draws.
  const glm::ivec4& drawn_rect() const { return slack > 0 ? slack_rect : texel_rect; }
  // The map drawn for this cascade serves `now`'s frame as a map drawn for `now` would, bit
  // for bit: the same box, and `now`'s receivers (dilated by their reach) inside this one's
  // caster planes (and slack) and its texels inside the texels drawn. Every caster that can
  // shade them was drawn, and a caster drawn beyond those changes no lookup of theirs (the
  // argument of caster_planes). A scene-sized box holds every caster and texel.
  bool serves(const ShadowCascade& now) const {
    if (!same_box(now)) return false;
    if (fits_scene) return now.fits_scene;
    const glm::ivec4& r = drawn_rect();
    if (now.fits_scene || now.texel_rect.x < r.x || now.texel_rect.y < r.y || now.texel_rect.z > r.z ||
        now.texel_rect.w > r.w)
      return false;
    // (less a millionth of the box: the slice's own corners lie on its planes, up to rounding,
    // and a reach holds a texel, a thousandth of the box, more than a lookup reads)
    const double tolerance = 1e-6 * radius;
    for (const glm::dvec4& p : caster_planes)
      for (const glm::dvec3& c : now.corners)
        if (p.x * c.x + p.y * c.y + p.z * c.z + p.w + slack < now.reach - tolerance) return false;
    return true;
  }
  // `now`'s box is this one's or a neighbour within one cell (the same size): the camera
  // walked rather than jumped since this cascade was fitted.
  bool next_to(const ShadowCascade& now) const {
    if (fits_scene || now.fits_scene || now.radius != radius) return false;
    const glm::dvec4 l = light_from_world * glm::dvec4(now.centre, 1.0);
    return std::abs(l.x) * radius <= 1.001 * cell && std::abs(l.y) * radius <= 1.001 * cell;
  }
};

// The cascades of `view` (none when s.shadow_map_size or s.shadow_cascades is 0): consecutive,
// cascade 0 starting at view.near, the last ending at min(view.far, s.shadow_distance). The
// scene box bounds how far towards the sun casters can be (its top, scene_max.y).
std::vector<ShadowCascade> fit_cascades(const CameraView& view, const RenderSettings& s,
                                        const glm::dvec3& scene_min, const glm::dvec3& scene_max);

// One visible instance, as uploaded to the GPU (std140-compatible, 80 bytes).
struct InstanceRecord {
  glm::mat4 world_from_object;
  uint32_t id = 0;
  uint32_t pad[3] = {0, 0, 0};
};
// The primitives of its mesh a draw takes. A shadow cascade redrawn as the camera moves
// draws a tree at its coarsest LOD as that LOD's foliage and its crown impostor's trunk prism
// (scene/far_lod.h): 20 triangles in place of the limb ribbons, about half of that LOD's
// triangles. The leaves and the trunk keep their shadows; against casters at LOD 0 about 1 %
// of a 1 km² frame's pixels change (BENCHMARKS.md). A tree without foliage (no crown: the
// impostor is a trunk alone) draws its coarsest LOD whole and no impostor.
enum class DrawParts : uint32_t {
  kAll = 0,
  kFoliage = 1,        // the leaf-class primitives, or all when there are none
  kImpostorTrunk = 2,  // a crown impostor's trunk, when it has a crown; else nothing
};
// Whether primitive `cls` of a mesh (`has_foliage`: any of its primitives is leaf-class) is drawn.
bool draws_part(DrawParts parts, SemanticClass cls, bool has_foliage);

// `count` instances of mesh `mesh` starting at `first` in DrawList::instances.
struct DrawRange {
  uint32_t mesh = 0;
  uint32_t first = 0;
  uint32_t count = 0;
  DrawParts parts = DrawParts::kAll;
};
struct DrawList {
  std::vector<DrawRange> draws;
  std::vector<InstanceRecord> instances;
  void clear() { draws.clear(), instances.clear(); }
};

// Chooses what to draw for a view. The default culls each instance's bounding sphere
// against the frustum and picks LOD 1 beyond lod_distance (ground cover is dropped beyond
// cover_distance). The quadtree adapter substitutes per-node selection.
class Visibility {
 public:
  virtual ~Visibility() = default;
  virtual void select(const RenderScene& scene, const CameraView& view,
                      const RenderSettings& settings, DrawList& out) = 0;
  // The shadow casters of one cascade's map at LOD `lod` (clamped per model): every casting
  // instance whose bounds may intersect the volume of `cascade.cull_from_world` (OpenGL clip
  // conventions, -w <= x, y, z <= w; an orthographic light box) and that `cascade.may_shade`.
  // The default culls RenderScene::batches' casters (select_shadow_casters).
  virtual void select_casters(const RenderScene& scene, const ShadowCascade& cascade, int lod,
                              DrawList& out);
  // Mesh `index` of scene.meshes with its data loaded, for upload. Streaming visibilities load
  // on demand (IoError naming the file when it cannot be read); the default returns
  // scene.meshes[index].
  virtual const RenderMesh& mesh(const RenderScene& scene, uint32_t index) { return scene.meshes[index]; }
  // Meshes `indices` of scene.meshes are about to be asked for (a draw list's meshes that are
  // not on the GPU): a streaming visibility reads their files at once, in parallel.
  virtual void prefetch(const RenderScene& scene, const std::vector<uint32_t>& indices) {
    (void)scene, (void)indices;
  }
  // Mesh `index` is on the GPU now: a streaming visibility drops its CPU data.
  virtual void uploaded(uint32_t index) { (void)index; }
  // After a frame's draws: GPU copies of meshes are held by the renderer, so a streaming
  // visibility releases the CPU data of meshes it handed out, and pages beyond its limits
  // (least recently used first, never one this frame used) until it holds `budget_bytes`.
  virtual void end_frame(uint64_t budget_bytes) { (void)budget_bytes; }
  // Bytes of pages and CPU mesh data held.
  virtual uint64_t resident_bytes() const { return 0; }
};
class InstanceVisibility final : public Visibility {
 public:
  void select(const RenderScene& scene, const CameraView& view, const RenderSettings& settings,
              DrawList& out) override;

 private:
  std::vector<std::vector<InstanceRecord>> buckets_;  // reused per LOD
};
// Every shadow-casting instance at LOD `lod` (clamped per batch) whose bounding sphere may
// intersect the light box of `cascade` and that it may_shade; null = no culling.
void select_shadow_casters(const RenderScene& scene, int lod, DrawList& out,
                           const ShadowCascade* cascade = nullptr);

struct PassTimes {
  double shadow_ms = 0, geometry_ms = 0, lighting_ms = 0, post_ms = 0, readback_ms = 0,
         cull_ms = 0, total_ms = 0, ssao_ms = 0, scatter_ms = 0;
  uint64_t triangles = 0, draws = 0, instances = 0;         // geometry pass
  uint64_t shadow_triangles = 0;                            // shadow pass (when it ran)
  // of shadow + geometry: reading and uploading the meshes first drawn this frame (streamed)
  double mesh_load_ms = 0;
  uint32_t shadow_cascades_drawn = 0;  // cascades re-rendered this frame (the others were kept)
  // per cascade (timed frames only: each cascade is finished before the next); CPU = process
  // CPU time, llvmpipe's threads included (steadier than wall time on a shared machine)
  double shadow_cascade_ms[kMaxShadowCascades] = {}, shadow_cascade_cpu_ms[kMaxShadowCascades] = {};
  uint64_t shadow_cascade_triangles[kMaxShadowCascades] = {};
};

// One rendered frame, rows top-down (EXR order).
struct FrameImage {
  int width = 0, height = 0;
  std::vector<uint16_t> rgba;      // half bits, linear HDR, 4 per pixel
  std::vector<float> depth;        // planar view-space depth (m); +inf on sky
  std::vector<uint16_t> normal;    // half bits, world-space unit surface normal, 3 per pixel
  std::vector<uint32_t> cls;       // SemanticClass
  std::vector<uint32_t> instance;  // instance id (render_scene.h ranges)
  std::vector<uint8_t> preview;    // tone-mapped, gamma-encoded RGB8, 3 per pixel
};

class Renderer {
 public:
  // Uploads the scene and builds the sky cube map. `visibility` may be null (the default
  // InstanceVisibility) and must outlive the renderer. Throws InternalError on GL failure.
  Renderer(const RenderSettings& settings, const RenderScene& scene, const EquirectImage& sky,
           Visibility* visibility = nullptr);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders one frame of `view` (its size must equal the settings' size). With `times`,
  // every pass is finished (glFinish) and timed: slower, for benchmarks.
  void render(const CameraView& view, FrameImage& out, PassTimes* times = nullptr);

  const RenderSettings& settings() const;
  // Bytes of mesh data held on the GPU (a streamed scene's resident meshes).
  uint64_t gpu_resident_bytes() const;
  // The first cascade's light matrix of the last frame (identity before the first frame).
  glm::mat4 light_from_world() const;
  // The cascades of the last frame.
  const std::vector<ShadowCascade>& shadow_cascades() const;
  // The last frame's triangles, draws, instances and cascades drawn, which every frame
  // counts; its times only when it was rendered with `times`.
  const PassTimes& last_frame() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sylva::render
