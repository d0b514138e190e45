#pragma once
// The GPU side of the renderer: the uploaded scene and one class per pass. Each pass owns
// its program and targets, created once; run() records GL commands only. New passes
// (SSAO + blur, leaf translucency, light scattering: the lighting-effects issue) are more
// classes of this shape, reading the G-buffer and feeding the lighting pass.
// Internal to the render stage (includes glad).

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "stages/render/gl_util.h"
#include "stages/render/renderer.h"

namespace sylva::render {

// Material flags, as the geometry and shadow shaders read them (SYLVA_MATERIAL_FLAGS).
enum MaterialFlag : int {
  kFlagAlphaTest = 1,
  kFlagTwoSided = 2,
  kFlagNormalMap = 4,
  kFlagTextured = 8,
  kFlagTranslucent = 16,
  kFlagGroundTint = 32,  // terrain: blends towards the ground cover's colour with distance
  kFlagCount = 64,       // combinations
};

// Terrain beyond the drawn ground cover takes the cover's colour, so that where the cards
// stop (render.cover_distance) the ground does not turn into a bare band: albedo →
// mix(albedo, colour, strength · smoothstep(start, end, distance from the eye)).
struct GroundTint {
  glm::vec3 colour{0};  // linear RGB
  float strength = 0;   // 0 = off
  float start = 0, end = 1;
  glm::vec3 eye{0};
  // The terrain square (min x, min z, max x, max z): ground beyond it (the apron,
  // terrain_apron.h) has no cover at all and takes the full tint a few metres past the edge.
  glm::vec4 edge{-1e30f, -1e30f, 1e30f, 1e30f};
};

// One program per combination of material flags, compiled on first use with the flags as a
// constant (SYLVA_MATERIAL_FLAGS), so that a material's switched-off features cost nothing:
// llvmpipe runs both sides of a branch under a mask, even a uniform one, so a single shader
// with a flags uniform paid every texture look-up of every feature for every fragment (and
// an opaque material could not use early depth writes, the shader containing a discard).
class MaterialPrograms {
 public:
  struct Variant {
    Program program;
    GLint albedo = -1, specular = -1, cls = -1, layer = -1;
  };
  // `relevant`: the flags the fragment shader reads; others are dropped before choosing.
  MaterialPrograms(std::string vertex, std::string fragment, int relevant);
  int relevant() const { return relevant_; }
  // The variant for `flags` (already masked by relevant()), compiled on first use.
  Variant& get(int flags);

 private:
  std::string vertex_, fragment_;
  int relevant_;
  std::array<std::unique_ptr<Variant>, kFlagCount> variants_;
};

// Meshes (one VAO/VBO/EBO each), the shared instance buffer and the material textures:
// four texture arrays (albedo, normal, translucency colour, HL2 coefficients) whose layers
// are the built-in textures (BuiltinTexture values) followed by the scene's material-set
// layers (RenderScene::layers).
class GpuScene {
 public:
  // `trilinear`: material textures filter between mip levels (else bilinear on the nearest).
  // A scene held whole in memory is uploaded here; a streamed scene's meshes are uploaded
  // when a draw first needs them, from `source` (Visibility::mesh; null: scene.meshes).
  GpuScene(const RenderScene& scene, bool trilinear, Visibility* source = nullptr);
  // Uploads `list.instances` into the instance buffer (grown when a list is larger).
  void upload_instances(const DrawList& list);
  // Draws every range of `list`, each primitive with the variant of `programs` for its
  // material's flags (minus `disabled`), setting its material uniforms. `begin` is called
  // with each variant's program the first time this call uses it, to set the pass's own
  // uniforms. Returns the number of triangles submitted.
  uint64_t draw(const DrawList& list, MaterialPrograms& programs, int disabled, bool shadow_pass,
                const std::function<void(GLuint program)>& begin);
  void bind_textures() const;
  // After a frame: a streamed scene releases the GPU copies of meshes this frame did not
  // draw, least recently used first, until the resident ones fit `budget_bytes`.
  void end_frame(uint64_t budget_bytes);
  uint64_t resident_bytes() const { return resident_bytes_; }
  uint64_t uploads() const { return uploads_; }
  uint64_t evictions() const { return evictions_; }
  // Wall ms spent reading, decoding and uploading meshes first needed by a draw, since the
  // process started (a streamed scene; the debug log's per-frame "mesh reads").
  double load_ms() const { return load_ms_; }

 private:
  struct Primitive {
    uint32_t first_index = 0, index_count = 0;
    int32_t base_vertex = 0;
    Material material;
  };
  struct GpuMesh {
    VertexArray vao;
    Buffer vertices, indices;
    std::vector<Primitive> primitives;
    uint64_t bytes = 0;
    bool resident = false;
  };
  void reserve_instances(size_t count);
  void upload_mesh(uint32_t index, const RenderMesh& mesh);
  const GpuMesh& resident(uint32_t index);  // uploads on first use
  const RenderScene& scene_;
  Visibility* source_;
  std::vector<GpuMesh> meshes_;
  std::vector<uint64_t> last_used_;  // frame number of the last draw of each mesh
  uint64_t frame_ = 1, resident_bytes_ = 0, uploads_ = 0, evictions_ = 0;
  double load_ms_ = 0;
  Buffer instances_;
  size_t instance_capacity_ = 0;
  Texture albedo_maps_, normal_maps_, translucency_maps_, hl2_maps_;
};

// The G-buffer's ids target holds the semantic class in its low bits (geometry.frag): the
// bits above carry the translucency colour, which readers of the class mask off.
inline constexpr uint32_t kGBufferClassMask = 0xffu;
static_assert(kClassCount <= kGBufferClassMask + 1, "the classes must fit in the low bits");

struct GBuffer {
  int width = 0, height = 0;
  Texture albedo, shading_normal, surface_normal, ids, depth;
  Framebuffer fbo;
  GBuffer(int w, int h);
};

// The shadow cascades: one layer of size² depth texels per cascade (a 2D array texture,
// compared LEQUAL, so a sampler2DArrayShadow reads 1 where lit).
class ShadowPass {
 public:
  ShadowPass(int size, int layers);
  // Renders `casters` into `layer` with light matrix `light_from_world` (ShadowCascade: depth
  // 0 towards the sun, ZERO_TO_ONE), drawing only into the texels of `rect` (x0, y0, x1, y1,
  // exclusive; the rest of the layer is cleared to "lit"); returns the triangles drawn.
  uint64_t run(GpuScene& scene, const DrawList& casters, const glm::mat4& light_from_world, int layer,
               const glm::ivec4& rect);
  GLuint map() const { return map_.get(); }
  int size() const { return size_; }
  int layers() const { return static_cast<int>(fbos_.size()); }

 private:
  int size_;
  Texture map_;
  std::vector<Framebuffer> fbos_;  // one per layer
  MaterialPrograms programs_;
};

class GeometryPass {
 public:
  GeometryPass();
  // `sun_direction` (unit, towards the sun) feeds the leaf translucency factor tau written
  // into the normals' alpha (0 when `translucency` is off). Without `normal_maps`
  // the shading normal is the interpolated mesh normal, and its target is not written: the
  // lighting pass (RenderSettings::normal_maps) then reads the surface normal.
  uint64_t run(GpuScene& scene, const DrawList& list, GBuffer& g, const glm::mat4& clip_from_world,
               const glm::vec3& sun_direction, bool translucency, bool normal_maps,
               const GroundTint& tint);

 private:
  MaterialPrograms programs_;
};

// Equirectangular image → cube map, once.
class SkyCube {
 public:
  SkyCube(const EquirectImage& image, int face_size);
  GLuint cube() const { return cube_.get(); }

 private:
  Texture cube_;
};

struct LightingInputs {
  glm::mat4 world_from_clip;
  glm::vec3 eye;
  glm::vec3 view_forward{0, 0, -1};     // unit optical axis (world): view depth picks the cascade
  std::vector<ShadowCascade> cascades;  // empty: no shadows
  GLuint shadow_map = 0;                // ShadowPass::map(), a layer per cascade
  int shadow_size = 1;
  float shadow_distance = 0;            // m of view depth; unshadowed beyond, fading before
  GLuint sky = 0;
  GLuint ao = 0;  // blurred SSAO; 0: no SSAO
  // The terrain square (min x, min z, max x, max z): ground beyond it fades into the sky map
  // over RenderSettings::terrain_haze metres past the edge.
  glm::vec4 terrain_edge{-1e30f, -1e30f, 1e30f, 1e30f};
};

class LightingPass {
 public:
  LightingPass(int width, int height);
  void run(const GBuffer& g, const LightingInputs& in, const RenderSettings& s, GLuint empty_vao);
  GLuint hdr() const { return hdr_.get(); }
  GLuint fbo() const { return fbo_.get(); }

 private:
  Texture hdr_;
  Framebuffer fbo_;
  Program program_;
};

// SSAO into a single-channel target, then the box blur into a second one. The kernel
// (kernel_size <= kMaxSsaoKernel samples in a 128-entry std140 uniform block) and the 4x4
// rotation noise are fixed at construction from RandomStreams keyed by constant ids.
class SsaoPass {
 public:
  SsaoPass(int width, int height, int kernel_size);
  void run(const GBuffer& g, const glm::mat4& clip_from_world, const RenderSettings& s,
           GLuint empty_vao);
  GLuint result() const { return blurred_.get(); }

 private:
  int width_, height_, kernel_size_;
  Texture raw_, blurred_, noise_;
  Framebuffer raw_fbo_, blurred_fbo_;
  Buffer kernel_;
  Program program_, blur_program_;
};

// Volumetric light scattering (Mitchell 2007): the occlusion buffer (sky only, clamped to
// s_max), then the radial blur towards the sun added to the lit HDR image.
class ScatterPass {
 public:
  ScatterPass(int width, int height);
  // `sun_pixel`: the projected sun in window pixels (caller checks that it is in front).
  void run(GLuint hdr, const GBuffer& g, const glm::vec2& sun_pixel, const RenderSettings& s,
           GLuint empty_vao);
  GLuint hdr() const { return hdr_.get(); }
  GLuint fbo() const { return fbo_.get(); }

 private:
  Texture hdr_, occlusion_;
  Framebuffer fbo_, occlusion_fbo_;
  Program program_, occlusion_program_;
};

class TonemapPass {
 public:
  TonemapPass(int width, int height);
  void run(GLuint hdr, const RenderSettings& s, GLuint empty_vao);
  GLuint fbo() const { return fbo_.get(); }

 private:
  int width_, height_;
  Texture ldr_;
  Framebuffer fbo_;
  Program program_;
};

}  // namespace sylva::render
