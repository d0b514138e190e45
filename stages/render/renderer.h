#pragma once
// The deferred renderer (seed paper §4, forestgenerator.md §7), per frame:
//   visibility  frustum culling + LOD selection on the CPU (Visibility, replaceable by the
//               quadtree's selection through the scene library)
//   shadow      orthographic depth map fitted to the scene box, rendered once (static sun)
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
  int shadow_map_size = 4096;  // 0 disables shadows
  int shadow_lod = 0;          // LOD drawn into the shadow map (high 0, low 1)
  double shadow_bias = 0.0015;
  double lod_distance = 60, cover_distance = 60;
  double far_lod_distance = std::numeric_limits<double>::infinity();  // trees at LOD 2 beyond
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

  // Throws InputError naming the keys when constraints across fields fail (near < far).
  static RenderSettings from(const RenderParams& p);
};

// One visible instance, as uploaded to the GPU (std140-compatible, 80 bytes).
struct InstanceRecord {
  glm::mat4 world_from_object;
  uint32_t id = 0;
  uint32_t pad[3] = {0, 0, 0};
};
// `count` instances of mesh `mesh` starting at `first` in DrawList::instances.
struct DrawRange {
  uint32_t mesh = 0;
  uint32_t first = 0;
  uint32_t count = 0;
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
};
class InstanceVisibility final : public Visibility {
 public:
  void select(const RenderScene& scene, const CameraView& view, const RenderSettings& settings,
              DrawList& out) override;

 private:
  std::vector<std::vector<InstanceRecord>> buckets_;  // reused per LOD
};
// Every shadow-casting instance at LOD `lod` (clamped per batch): the shadow map's list.
void select_shadow_casters(const RenderScene& scene, int lod, DrawList& out);

struct PassTimes {
  double shadow_ms = 0, geometry_ms = 0, lighting_ms = 0, post_ms = 0, readback_ms = 0,
         cull_ms = 0, total_ms = 0, ssao_ms = 0, scatter_ms = 0;
  uint64_t triangles = 0, draws = 0, instances = 0;         // geometry pass
  uint64_t shadow_triangles = 0;                            // shadow pass (when it ran)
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
  glm::mat4 light_from_world() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sylva::render
