#include "stages/render/passes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <utility>

#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <glm/gtc/type_precision.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "stages/render/materials.h"

namespace sylva::render {

namespace {

// 36 bytes: directions as snorm16 (the GPU normalises them to [-1, 1]; the mesh files hold
// normals to 12 bits, so nothing is lost), a quarter less vertex memory than float32 —
// llvmpipe keeps buffers in the process's memory, which a streaming scene budgets.
struct Vertex {
  glm::vec3 position;
  glm::i16vec4 normal;   // xyz, w unused
  glm::i16vec4 tangent;  // xyz, w = handedness
  glm::vec2 uv;
};
glm::i16vec4 snorm16(const glm::vec4& v) {
  return glm::i16vec4(glm::round(glm::clamp(v, -1.0f, 1.0f) * 32767.0f));
}
static_assert(sizeof(Vertex) == 36);
static_assert(sizeof(InstanceRecord) == 80);

constexpr int kTextureSize = kMaterialLayerSize;
constexpr int kTextureLevels = 9;  // 256 → 1
static_assert(kTextureSize == 1 << (kTextureLevels - 1));

glm::vec4 fallback_tangent(const glm::vec3& n) {
  glm::vec3 a = std::abs(n.y) < 0.99f ? glm::vec3(0, 1, 0) : glm::vec3(1, 0, 0);
  return glm::vec4(glm::normalize(glm::cross(a, n)), 1.0f);
}

bool textured(const Material& m) { return m.layer >= 0 || m.texture != BuiltinTexture::kNone; }

int material_flags(const Material& m) {
  int f = 0;
  if (m.alpha_mask && textured(m)) f |= kFlagAlphaTest;
  if (m.double_sided) f |= kFlagTwoSided;
  if (m.normal_map) f |= kFlagNormalMap;
  if (textured(m)) f |= kFlagTextured;
  if (m.translucent) f |= kFlagTranslucent;
  if (m.cls == SemanticClass::kTerrain) f |= kFlagGroundTint;
  return f;
}

int texture_layer(const Material& m) {
  return m.layer >= 0 ? kBuiltinTextureCount + m.layer : static_cast<int>(m.texture);
}

// Uploads one layer with its mip chain. Coverage-preserving alpha mips for cut-out maps.
void upload_layer(GLuint array, int layer, TextureImage img, bool preserve_coverage) {
  SYLVA_CHECK_EQ(img.size, kTextureSize);
  const double coverage = preserve_coverage ? alpha_coverage(img) : 0.0;
  for (int level = 0; level < kTextureLevels; ++level) {
    glTextureSubImage3D(array, level, 0, 0, layer, img.size, img.size, 1, GL_RGBA, GL_UNSIGNED_BYTE,
                        img.rgba.data());
    if (level + 1 < kTextureLevels) img = next_mip(img, preserve_coverage, coverage);
  }
}

}  // namespace

// ---- GpuScene -----------------------------------------------------------------------

GpuScene::GpuScene(const RenderScene& scene, bool trilinear, Visibility* source)
    : scene_(scene), source_(source) {
  // Mutable storage: a frame with more instances than any before re-specifies it under the
  // same name, which every VAO's binding keeps.
  instances_ = make_buffer();
  reserve_instances(std::max<size_t>(1, std::min<size_t>(scene.instance_count(), size_t{1} << 16)));
  meshes_.resize(scene.meshes.size());
  last_used_.assign(scene.meshes.size(), 0);
  // a scene held whole in memory is uploaded now, as before streaming: frames do not pay it
  if (!scene.streamed)
    for (uint32_t m = 0; m < scene.meshes.size(); ++m) upload_mesh(m, scene.meshes[m]);

  // material textures: the built-in layers, then the material set's
  const int layer_count = kBuiltinTextureCount + static_cast<int>(scene.layers.size());
  albedo_maps_ = make_texture(GL_TEXTURE_2D_ARRAY);
  normal_maps_ = make_texture(GL_TEXTURE_2D_ARRAY);
  translucency_maps_ = make_texture(GL_TEXTURE_2D_ARRAY);
  hl2_maps_ = make_texture(GL_TEXTURE_2D_ARRAY);
  const std::pair<GLuint, GLenum> arrays[] = {{albedo_maps_.get(), GL_SRGB8_ALPHA8},
                                              {normal_maps_.get(), GL_RGBA8},
                                              {translucency_maps_.get(), GL_SRGB8_ALPHA8},
                                              {hl2_maps_.get(), GL_RGBA8}};
  for (auto [t, format] : arrays) {
    glTextureStorage3D(t, kTextureLevels, format, kTextureSize, kTextureSize, layer_count);
    glTextureParameteri(t, GL_TEXTURE_MIN_FILTER, trilinear ? GL_LINEAR_MIPMAP_LINEAR : GL_LINEAR_MIPMAP_NEAREST);
    glTextureParameteri(t, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTextureParameteri(t, GL_TEXTURE_WRAP_S, GL_REPEAT);
    glTextureParameteri(t, GL_TEXTURE_WRAP_T, GL_REPEAT);
  }
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  // built-in layers: translucency colour = albedo, the reference's constant HL2 value 0.5
  const TextureImage half = constant_texture(kTextureSize, 128, 128, 128);
  for (int layer = 0; layer < kBuiltinTextureCount; ++layer) {
    auto bt = static_cast<BuiltinTexture>(layer);
    TextureImage a = builtin_albedo(bt, kTextureSize);
    upload_layer(albedo_maps_.get(), layer, a, true);
    upload_layer(translucency_maps_.get(), layer, a, false);
    upload_layer(normal_maps_.get(), layer, builtin_normal(bt, kTextureSize), false);
    upload_layer(hl2_maps_.get(), layer, half, false);
  }
  for (size_t i = 0; i < scene.layers.size(); ++i) {
    const MaterialLayer& l = scene.layers[i];
    const int layer = kBuiltinTextureCount + static_cast<int>(i);
    upload_layer(albedo_maps_.get(), layer, l.albedo, l.alpha_mask);
    upload_layer(normal_maps_.get(), layer, l.normal, false);
    upload_layer(translucency_maps_.get(), layer, l.translucency, false);
    upload_layer(hl2_maps_.get(), layer, l.hl2, false);
  }
  check_gl("scene upload");
}

void GpuScene::reserve_instances(size_t count) {
  if (count <= instance_capacity_) return;
  // grow by half again, so that a camera path's slowly rising counts re-specify rarely
  instance_capacity_ = std::max(count, instance_capacity_ + instance_capacity_ / 2);
  glNamedBufferData(instances_.get(), static_cast<GLsizeiptr>(instance_capacity_ * sizeof(InstanceRecord)),
                    nullptr, GL_DYNAMIC_DRAW);
}

void GpuScene::upload_mesh(uint32_t index, const RenderMesh& rm) {
  GpuMesh& gm = meshes_.at(index);
  std::vector<Vertex> vertices;
  std::vector<uint32_t> indices;
  // sized once: growing them vertex by vertex copied and faulted in each mesh about twice
  vertices.reserve(rm.mesh.vertex_count());
  indices.reserve(3 * rm.mesh.triangle_count());
  gm.primitives.clear();
  for (size_t pi = 0; pi < rm.mesh.primitives.size(); ++pi) {
    const MeshPrimitive& p = rm.mesh.primitives[pi];
    Primitive prim;
    prim.first_index = static_cast<uint32_t>(indices.size());
    prim.index_count = static_cast<uint32_t>(p.indices.size());
    prim.base_vertex = static_cast<int32_t>(vertices.size());
    prim.material = rm.materials.at(pi);
    for (size_t i = 0; i < p.positions.size(); ++i) {
      Vertex v;
      v.position = p.positions[i];
      const glm::vec3 n = p.normals.empty() ? glm::vec3(0, 1, 0) : p.normals[i];
      v.normal = snorm16(glm::vec4(n, 0.0f));
      v.tangent = snorm16(p.tangents.size() == p.positions.size() ? p.tangents[i] : fallback_tangent(n));
      v.uv = p.uvs.size() == p.positions.size() ? p.uvs[i] : glm::vec2(0);
      vertices.push_back(v);
    }
    indices.insert(indices.end(), p.indices.begin(), p.indices.end());
    gm.primitives.push_back(prim);
  }
  gm.vao = make_vertex_array();
  gm.vertices = make_buffer();
  gm.indices = make_buffer();
  glNamedBufferStorage(gm.vertices.get(), static_cast<GLsizeiptr>(std::max<size_t>(1, vertices.size()) * sizeof(Vertex)),
                       vertices.empty() ? nullptr : vertices.data(), 0);
  glNamedBufferStorage(gm.indices.get(), static_cast<GLsizeiptr>(std::max<size_t>(1, indices.size()) * sizeof(uint32_t)),
                       indices.empty() ? nullptr : indices.data(), 0);
  GLuint vao = gm.vao.get();
  glVertexArrayVertexBuffer(vao, 0, gm.vertices.get(), 0, sizeof(Vertex));
  glVertexArrayElementBuffer(vao, gm.indices.get());
  const GLuint offsets[4] = {offsetof(Vertex, position), offsetof(Vertex, normal),
                             offsetof(Vertex, tangent), offsetof(Vertex, uv)};
  const GLint sizes[4] = {3, 3, 4, 2};
  for (GLuint a = 0; a < 4; ++a) {
    const bool direction = a == 1 || a == 2;
    glEnableVertexArrayAttrib(vao, a);
    glVertexArrayAttribFormat(vao, a, sizes[a], direction ? GL_SHORT : GL_FLOAT, direction ? GL_TRUE : GL_FALSE,
                              offsets[a]);
    glVertexArrayAttribBinding(vao, a, 0);
  }
  glVertexArrayVertexBuffer(vao, 1, instances_.get(), 0, sizeof(InstanceRecord));
  glVertexArrayBindingDivisor(vao, 1, 1);
  for (GLuint c = 0; c < 4; ++c) {
    glEnableVertexArrayAttrib(vao, 4 + c);
    glVertexArrayAttribFormat(vao, 4 + c, 4, GL_FLOAT, GL_FALSE, c * 16);
    glVertexArrayAttribBinding(vao, 4 + c, 1);
  }
  glEnableVertexArrayAttrib(vao, 8);
  glVertexArrayAttribIFormat(vao, 8, 1, GL_UNSIGNED_INT, offsetof(InstanceRecord, id));
  glVertexArrayAttribBinding(vao, 8, 1);
  gm.bytes = vertices.size() * sizeof(Vertex) + indices.size() * sizeof(uint32_t);
  gm.resident = true;
  resident_bytes_ += gm.bytes;
}

const GpuScene::GpuMesh& GpuScene::resident(uint32_t index) {
  GpuMesh& gm = meshes_.at(index);
  last_used_[index] = frame_;
  if (!gm.resident) {
    upload_mesh(index, source_ ? source_->mesh(scene_, index) : scene_.meshes.at(index));
    if (source_) source_->uploaded(index);
    ++uploads_;
  }
  return gm;
}

void GpuScene::end_frame(uint64_t budget_bytes) {
  // Least recently used first, never one this frame drew; ties by index (deterministic).
  if (scene_.streamed && resident_bytes_ > budget_bytes) {
    std::vector<uint32_t> order;
    for (uint32_t m = 0; m < meshes_.size(); ++m)
      if (meshes_[m].resident && last_used_[m] != frame_) order.push_back(m);
    std::stable_sort(order.begin(), order.end(),
                     [&](uint32_t a, uint32_t b) { return last_used_[a] < last_used_[b]; });
    for (uint32_t m : order) {
      if (resident_bytes_ <= budget_bytes) break;
      GpuMesh& gm = meshes_[m];
      resident_bytes_ -= gm.bytes;
      gm = GpuMesh{};
      ++evictions_;
    }
  }
  ++frame_;
}

void GpuScene::upload_instances(const DrawList& list) {
  reserve_instances(list.instances.size());
  if (!list.instances.empty())
    glNamedBufferSubData(instances_.get(), 0,
                         static_cast<GLsizeiptr>(list.instances.size() * sizeof(InstanceRecord)),
                         list.instances.data());
}

void GpuScene::bind_textures() const {
  glBindTextureUnit(0, albedo_maps_.get());
  glBindTextureUnit(1, normal_maps_.get());
  glBindTextureUnit(2, translucency_maps_.get());
  glBindTextureUnit(3, hl2_maps_.get());
}

uint64_t GpuScene::draw(const DrawList& list, MaterialPrograms& programs, int disabled,
                        bool shadow_pass, const std::function<void(GLuint program)>& begin) {
  if (source_) {
    // What this list draws that is not on the GPU yet, read in parallel batches and uploaded
    // batch by batch, so that at most one batch is held twice (CPU and GPU) at a time. Two
    // meshes per reading thread keep the threads busy; a larger batch only holds more
    // decoded meshes at once (16 on 2 cores: a few hundred MiB of the 1 km² peak RSS).
    const size_t kBatch = std::max<size_t>(4, 2 * static_cast<size_t>(tbb::this_task_arena::max_concurrency()));
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<uint32_t> missing;
    for (const DrawRange& r : list.draws)
      if (r.count > 0 && !meshes_.at(r.mesh).resident &&
          std::find(missing.begin(), missing.end(), r.mesh) == missing.end())
        missing.push_back(r.mesh);
    auto batch_at = [&](size_t first) {
      return std::vector<uint32_t>(missing.begin() + static_cast<std::ptrdiff_t>(std::min(first, missing.size())),
                                   missing.begin() + static_cast<std::ptrdiff_t>(std::min(first + kBatch, missing.size())));
    };
    // The next batch is read on a worker while this thread uploads the current one (the GL
    // calls stay here): the upload's vertex conversion and copies are serial, so without the
    // overlap the second core idled through them.
    std::vector<uint32_t> next = batch_at(0);
    if (!next.empty()) source_->prefetch(scene_, next);
    tbb::task_group reading;
    for (size_t first = 0; first < missing.size(); first += kBatch) {
      const std::vector<uint32_t> batch = std::move(next);
      next = batch_at(first + kBatch);
      if (!next.empty()) reading.run([this, &next] { source_->prefetch(scene_, next); });
      try {
        for (uint32_t m : batch) resident(m);
      } catch (...) {
        try { reading.wait(); } catch (...) {}  // the first failure is the one reported
        throw;
      }
      reading.wait();
    }
    if (!missing.empty())
      load_ms_ += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  }
  std::array<bool, kFlagCount> begun{};
  GLuint current = 0;
  uint64_t triangles = 0;
  bool culling = true;
  glEnable(GL_CULL_FACE);
  for (const DrawRange& r : list.draws) {
    if (r.count == 0) continue;
    const GpuMesh& m = resident(r.mesh);
    const bool has_foliage = r.parts != DrawParts::kAll &&
                             std::any_of(m.primitives.begin(), m.primitives.end(), [](const Primitive& p) {
                               return p.index_count > 0 && p.material.cls == SemanticClass::kLeaves;
                             });
    glBindVertexArray(m.vao.get());
    for (const Primitive& p : m.primitives) {
      if (p.index_count == 0) continue;
      const Material& mat = p.material;
      if (!draws_part(r.parts, mat.cls, has_foliage)) continue;
      const int flags = material_flags(mat) & ~disabled & programs.relevant();
      MaterialPrograms::Variant& v = programs.get(flags);
      const GLuint program = v.program.get();
      if (program != current) {
        glUseProgram(program);
        current = program;
        if (!begun[static_cast<size_t>(flags)]) {
          begin(program);
          begun[static_cast<size_t>(flags)] = true;
        }
      }
      bool cull = !mat.double_sided && !shadow_pass;
      if (cull != culling) {
        cull ? glEnable(GL_CULL_FACE) : glDisable(GL_CULL_FACE);
        culling = cull;
      }
      if (v.albedo >= 0) glProgramUniform3f(program, v.albedo, mat.albedo.r, mat.albedo.g, mat.albedo.b);
      if (v.specular >= 0) glProgramUniform1f(program, v.specular, mat.specular);
      if (v.cls >= 0) glProgramUniform1ui(program, v.cls, static_cast<GLuint>(mat.cls));
      if (v.layer >= 0) glProgramUniform1i(program, v.layer, texture_layer(mat));
      glDrawElementsInstancedBaseVertexBaseInstance(
          GL_TRIANGLES, static_cast<GLsizei>(p.index_count), GL_UNSIGNED_INT,
          reinterpret_cast<const void*>(static_cast<uintptr_t>(p.first_index) * sizeof(uint32_t)),
          static_cast<GLsizei>(r.count), p.base_vertex, r.first);
      triangles += static_cast<uint64_t>(p.index_count / 3) * r.count;
    }
  }
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  return triangles;
}

// ---- material programs ----------------------------------------------------------------

MaterialPrograms::MaterialPrograms(std::string vertex, std::string fragment, int relevant)
    : vertex_(std::move(vertex)), fragment_(std::move(fragment)), relevant_(relevant) {}

MaterialPrograms::Variant& MaterialPrograms::get(int flags) {
  SYLVA_CHECK(flags >= 0 && flags < kFlagCount && (flags & ~relevant_) == 0);
  std::unique_ptr<Variant>& slot = variants_[static_cast<size_t>(flags)];
  if (!slot) {
    auto v = std::make_unique<Variant>();
    v->program = make_program(vertex_, fragment_,
                              "#define SYLVA_MATERIAL_FLAGS " + std::to_string(flags) + "\n");
    const GLuint p = v->program.get();
    v->albedo = glGetUniformLocation(p, "u_albedo");
    v->specular = glGetUniformLocation(p, "u_specular");
    v->cls = glGetUniformLocation(p, "u_class");
    v->layer = glGetUniformLocation(p, "u_layer");
    slot = std::move(v);
  }
  return *slot;
}

// ---- G-buffer -------------------------------------------------------------------------

GBuffer::GBuffer(int w, int h) : width(w), height(h) {
  albedo = make_texture_2d(GL_RGBA8, w, h);
  shading_normal = make_texture_2d(GL_RGBA16F, w, h);
  surface_normal = make_texture_2d(GL_RGBA16F, w, h);
  ids = make_texture_2d(GL_RG32UI, w, h);
  depth = make_texture_2d(GL_DEPTH_COMPONENT32F, w, h);
  // SSAO samples depth bilinearly (texelFetch elsewhere ignores the filter)
  glTextureParameteri(depth.get(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(depth.get(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(depth.get(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(depth.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  fbo = make_framebuffer();
  glNamedFramebufferTexture(fbo.get(), GL_COLOR_ATTACHMENT0, albedo.get(), 0);
  glNamedFramebufferTexture(fbo.get(), GL_COLOR_ATTACHMENT1, shading_normal.get(), 0);
  glNamedFramebufferTexture(fbo.get(), GL_COLOR_ATTACHMENT2, surface_normal.get(), 0);
  glNamedFramebufferTexture(fbo.get(), GL_COLOR_ATTACHMENT3, ids.get(), 0);
  glNamedFramebufferTexture(fbo.get(), GL_DEPTH_ATTACHMENT, depth.get(), 0);
  const GLenum bufs[4] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                          GL_COLOR_ATTACHMENT3};
  glNamedFramebufferDrawBuffers(fbo.get(), 4, bufs);
  if (glCheckNamedFramebufferStatus(fbo.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw InternalError("the G-buffer framebuffer is incomplete");
}

// ---- shadow ---------------------------------------------------------------------------

// The shadow shader reads only the alpha test (and needs a texture for it).
ShadowPass::ShadowPass(int size, int layers)
    : size_(std::max(1, size)),
      programs_("geometry.vert", "shadow.frag", kFlagAlphaTest | kFlagTextured) {
  const int n = std::max(1, layers);
  map_ = make_texture(GL_TEXTURE_2D_ARRAY);
  glTextureStorage3D(map_.get(), 1, GL_DEPTH_COMPONENT32F, size_, size_, n);
  glTextureParameteri(map_.get(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(map_.get(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTextureParameteri(map_.get(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(map_.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTextureParameteri(map_.get(), GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTextureParameteri(map_.get(), GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  const float one = 1.0f;
  for (int layer = 0; layer < n; ++layer) {
    Framebuffer fbo = make_framebuffer();
    glNamedFramebufferTextureLayer(fbo.get(), GL_DEPTH_ATTACHMENT, map_.get(), 0, layer);
    glNamedFramebufferDrawBuffer(fbo.get(), GL_NONE);
    glNamedFramebufferReadBuffer(fbo.get(), GL_NONE);
    if (glCheckNamedFramebufferStatus(fbo.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw InternalError("the shadow-map framebuffer is incomplete");
    // a layer that was never rendered reads as "lit"
    glClearNamedFramebufferfv(fbo.get(), GL_DEPTH, 0, &one);
    fbos_.push_back(std::move(fbo));
  }
}

uint64_t ShadowPass::run(GpuScene& scene, const DrawList& casters, const glm::mat4& light_from_world,
                         int layer, const glm::ivec4& rect) {
  const GLuint fbo = fbos_.at(static_cast<size_t>(layer)).get();
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glViewport(0, 0, size_, size_);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_LESS);
  // Casters nearer the sun than the box (culled by bounding spheres, so parts of them can be)
  // are clamped to depth 0 instead of clipped away: they still shade what lies below.
  glEnable(GL_DEPTH_CLAMP);
  const float one = 1.0f;
  glClearNamedFramebufferfv(fbo, GL_DEPTH, 0, &one);
  // fragments outside the texels receivers read are not shaded (llvmpipe bins by tile, so
  // whole tiles outside the rectangle cost nothing)
  glEnable(GL_SCISSOR_TEST);
  glScissor(rect.x, rect.y, std::max(0, rect.z - rect.x), std::max(0, rect.w - rect.y));
  scene.bind_textures();
  scene.upload_instances(casters);
  uint64_t tris = scene.draw(casters, programs_, 0, true, [&](GLuint program) {
    set_uniform(program, "u_clip_from_world", light_from_world);
  });
  glDisable(GL_SCISSOR_TEST);
  glDisable(GL_DEPTH_CLAMP);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("shadow pass");
  return tris;
}

// ---- geometry -------------------------------------------------------------------------

GeometryPass::GeometryPass() : programs_("geometry.vert", "geometry.frag", kFlagCount - 1) {}

uint64_t GeometryPass::run(GpuScene& scene, const DrawList& list, GBuffer& g,
                           const glm::mat4& clip_from_world, const glm::vec3& sun_direction,
                           bool translucency, bool normal_maps, const GroundTint& tint) {
  glBindFramebuffer(GL_FRAMEBUFFER, g.fbo.get());
  glViewport(0, 0, g.width, g.height);
  glEnable(GL_DEPTH_TEST);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_GREATER);  // reversed Z: 1 at near, 0 at far
  // Without normal maps the shading normal is the surface normal, which the lighting reads
  // in its place: the target is left out (llvmpipe then neither clears nor writes it).
  const GLenum shading = normal_maps ? GL_COLOR_ATTACHMENT1 : GL_NONE;
  const GLenum bufs[4] = {GL_COLOR_ATTACHMENT0, shading, GL_COLOR_ATTACHMENT2,
                          GL_COLOR_ATTACHMENT3};
  glNamedFramebufferDrawBuffers(g.fbo.get(), 4, bufs);
  const float zero4[4] = {0, 0, 0, 0};
  const GLuint ids_clear[4] = {static_cast<GLuint>(SemanticClass::kSky), kNoInstance, 0, 0};
  const float depth_clear = 0.0f;
  glClearNamedFramebufferfv(g.fbo.get(), GL_COLOR, 0, zero4);
  if (normal_maps) glClearNamedFramebufferfv(g.fbo.get(), GL_COLOR, 1, zero4);
  glClearNamedFramebufferfv(g.fbo.get(), GL_COLOR, 2, zero4);
  glClearNamedFramebufferuiv(g.fbo.get(), GL_COLOR, 3, ids_clear);
  glClearNamedFramebufferfv(g.fbo.get(), GL_DEPTH, 0, &depth_clear);
  scene.bind_textures();
  scene.upload_instances(list);
  // with the effect off, translucent materials use the variant without the term (tau = 0)
  const int disabled = (translucency ? 0 : kFlagTranslucent) | (normal_maps ? 0 : kFlagNormalMap) |
                       (tint.strength > 0 ? 0 : kFlagGroundTint);
  uint64_t tris = scene.draw(list, programs_, disabled, false, [&](GLuint program) {
    set_uniform(program, "u_clip_from_world", clip_from_world);
    set_uniform(program, "u_sun_direction", sun_direction);
    set_uniform(program, "u_eye", tint.eye);  // uniforms a variant lacks are ignored (-1)
    set_uniform(program, "u_tint_colour", tint.colour);
    set_uniform(program, "u_tint_ramp", glm::vec3(tint.start, tint.end, tint.strength));
    set_uniform(program, "u_tint_edge", tint.edge);
  });
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("geometry pass");
  return tris;
}

// ---- sky ------------------------------------------------------------------------------

SkyCube::SkyCube(const EquirectImage& image, int face_size) {
  SYLVA_CHECK(image.width > 0 && image.height > 0);
  Texture equirect = make_texture(GL_TEXTURE_2D);
  glTextureStorage2D(equirect.get(), 1, GL_RGB32F, image.width, image.height);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage2D(equirect.get(), 0, 0, 0, image.width, image.height, GL_RGB, GL_FLOAT,
                      image.rgb.data());
  glTextureParameteri(equirect.get(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(equirect.get(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(equirect.get(), GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTextureParameteri(equirect.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);

  cube_ = make_texture(GL_TEXTURE_CUBE_MAP);
  glTextureStorage2D(cube_.get(), 1, GL_RGBA16F, face_size, face_size);
  glTextureParameteri(cube_.get(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(cube_.get(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTextureParameteri(cube_.get(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(cube_.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTextureParameteri(cube_.get(), GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
  glEnable(GL_TEXTURE_CUBE_MAP_SEAMLESS);

  Program program = make_program("fullscreen.vert", "equirect_to_cube.frag");
  Framebuffer fbo = make_framebuffer();
  VertexArray vao = make_vertex_array();
  glUseProgram(program.get());
  set_uniform(program.get(), "u_size", face_size);
  glBindTextureUnit(0, equirect.get());
  glBindVertexArray(vao.get());
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glViewport(0, 0, face_size, face_size);
  for (int face = 0; face < 6; ++face) {
    glNamedFramebufferTextureLayer(fbo.get(), GL_COLOR_ATTACHMENT0, cube_.get(), 0, face);
    glNamedFramebufferDrawBuffer(fbo.get(), GL_COLOR_ATTACHMENT0);
    if (glCheckNamedFramebufferStatus(fbo.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw InternalError("the sky cube-map framebuffer is incomplete");
    glBindFramebuffer(GL_FRAMEBUFFER, fbo.get());
    set_uniform(program.get(), "u_face", face);
    glDrawArrays(GL_TRIANGLES, 0, 3);
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  glFinish();  // the temporaries above are deleted on return
  check_gl("sky cube map");
}

// ---- lighting -------------------------------------------------------------------------

LightingPass::LightingPass(int width, int height) {
  hdr_ = make_texture_2d(GL_RGBA16F, width, height);
  fbo_ = make_framebuffer();
  glNamedFramebufferTexture(fbo_.get(), GL_COLOR_ATTACHMENT0, hdr_.get(), 0);
  glNamedFramebufferDrawBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  glNamedFramebufferReadBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  if (glCheckNamedFramebufferStatus(fbo_.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw InternalError("the lighting framebuffer is incomplete");
  program_ = make_program("fullscreen.vert", "lighting.frag");
}

namespace {
// Per cascade: the light matrix and (far view depth, world texel, depth bias in the cascade's
// depth units, 0). The bias is shadow_bias of the light box's width (its texel times the map
// size), so it is the same number of texels in every cascade.
void set_shadow_uniforms(GLuint p, const LightingInputs& in, const RenderSettings& s) {
  const int n = static_cast<int>(std::min<size_t>(in.cascades.size(), kMaxShadowCascades));
  glm::mat4 light[kMaxShadowCascades];
  glm::vec4 params[kMaxShadowCascades];
  for (int c = 0; c < kMaxShadowCascades; ++c) {
    light[c] = glm::mat4(1), params[c] = glm::vec4(0);
    if (c >= n) continue;
    const ShadowCascade& sc = in.cascades[static_cast<size_t>(c)];
    light[c] = glm::mat4(sc.light_from_world);
    params[c] = glm::vec4(static_cast<float>(sc.far), static_cast<float>(sc.texel),
                          static_cast<float>(s.shadow_bias * 2 * sc.radius / sc.depth_range), 0.0f);
  }
  set_uniform(p, "u_cascades", n);
  glProgramUniformMatrix4fv(p, glGetUniformLocation(p, "u_light_from_world"), kMaxShadowCascades,
                            GL_FALSE, &light[0][0][0]);
  glProgramUniform4fv(p, glGetUniformLocation(p, "u_cascade"), kMaxShadowCascades, &params[0][0]);
  set_uniform(p, "u_view_forward", in.view_forward);
  set_uniform(p, "u_near", static_cast<float>(n > 0 ? in.cascades[0].near : 0.0));
  set_uniform(p, "u_shadow_distance", in.shadow_distance);
  set_uniform(p, "u_shadow_texel", 1.0f / static_cast<float>(in.shadow_size));
}
}  // namespace

void LightingPass::run(const GBuffer& g, const LightingInputs& in, const RenderSettings& s,
                       GLuint empty_vao) {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  glViewport(0, 0, g.width, g.height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  GLuint p = program_.get();
  glUseProgram(p);
  set_uniform(p, "u_world_from_clip", in.world_from_clip);
  set_uniform(p, "u_eye", in.eye);
  set_uniform(p, "u_sun_direction", glm::vec3(glm::normalize(s.sun_direction)));
  set_uniform(p, "u_sun_colour", glm::vec3(s.sun_colour));
  set_uniform(p, "u_ambient", static_cast<float>(s.ambient));
  set_uniform(p, "u_specular_power", static_cast<float>(s.specular_power));
  set_shadow_uniforms(p, in, s);
  set_uniform(p, "u_sky_strength", static_cast<float>(s.sky_strength));
  set_uniform(p, "u_terrain_edge", in.terrain_edge);
  set_uniform(p, "u_terrain_haze", static_cast<float>(s.terrain_haze));
  set_uniform(p, "u_ssao", in.ao != 0 ? 1 : 0);
  // Habel et al.'s normalisation sqrt(3 / (2 pi)) (the reference omits it)
  const double translucency = s.translucency ? s.translucency_factor * std::sqrt(3.0 / (2.0 * 3.14159265358979323846)) : 0.0;
  set_uniform(p, "u_translucency", static_cast<float>(translucency));
  glProgramUniform2f(p, glGetUniformLocation(p, "u_viewport"), static_cast<float>(g.width),
                     static_cast<float>(g.height));
  glBindTextureUnit(0, g.depth.get());
  glBindTextureUnit(1, g.albedo.get());
  glBindTextureUnit(2, s.normal_maps ? g.shading_normal.get() : g.surface_normal.get());
  glBindTextureUnit(3, in.shadow_map);
  glBindTextureUnit(4, in.sky);
  glBindTextureUnit(5, in.ao);
  glBindTextureUnit(6, g.ids.get());
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("lighting pass");
}

// ---- SSAO -----------------------------------------------------------------------------

std::vector<glm::vec4> make_ssao_kernel(int kernel_size) {
  SYLVA_CHECK(kernel_size >= 1 && kernel_size <= kMaxSsaoKernel);
  std::vector<glm::vec4> k(kMaxSsaoKernel, glm::vec4(0));
  RandomStream rng(0x55a0'6e12ULL, {static_cast<uint64_t>(kernel_size)});
  for (int i = 0; i < kernel_size; ++i) {
    glm::dvec3 d(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 1));
    if (glm::length(d) < 1e-6) d = {0, 0, 1};
    d = glm::normalize(d) * rng.next_double();
    double f = static_cast<double>(i) / kernel_size;
    d *= 0.1 + 0.9 * f * f;  // more samples near the centre
    k[i] = glm::vec4(glm::vec3(d), 0.0f);
  }
  return k;
}

SsaoPass::SsaoPass(int width, int height, int kernel_size)
    : width_(width), height_(height), kernel_size_(kernel_size) {
  raw_ = make_texture_2d(GL_R16F, width, height);
  blurred_ = make_texture_2d(GL_R16F, width, height);
  raw_fbo_ = make_framebuffer();
  blurred_fbo_ = make_framebuffer();
  for (auto [fbo, tex] : {std::pair{raw_fbo_.get(), raw_.get()}, std::pair{blurred_fbo_.get(), blurred_.get()}}) {
    glNamedFramebufferTexture(fbo, GL_COLOR_ATTACHMENT0, tex, 0);
    glNamedFramebufferDrawBuffer(fbo, GL_COLOR_ATTACHMENT0);
    if (glCheckNamedFramebufferStatus(fbo, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw InternalError("the SSAO framebuffer is incomplete");
  }
  const std::vector<glm::vec4> kernel = make_ssao_kernel(kernel_size);
  kernel_ = make_buffer();
  glNamedBufferStorage(kernel_.get(), static_cast<GLsizeiptr>(kernel.size() * sizeof(glm::vec4)),
                       kernel.data(), 0);
  // 4x4 rotations: (cos a, sin a), a from a stream per texel
  std::vector<float> noise(16 * 2);
  for (int i = 0; i < 16; ++i) {
    RandomStream rng(0x55a0'0015eULL, {static_cast<uint64_t>(i)});
    double a = rng.uniform(0, 2 * 3.14159265358979323846);
    noise[i * 2] = static_cast<float>(std::cos(a));
    noise[i * 2 + 1] = static_cast<float>(std::sin(a));
  }
  noise_ = make_texture_2d(GL_RG32F, 4, 4);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage2D(noise_.get(), 0, 0, 0, 4, 4, GL_RG, GL_FLOAT, noise.data());
  program_ = make_program("fullscreen.vert", "ssao.frag");
  blur_program_ = make_program("fullscreen.vert", "ssao_blur.frag");
  check_gl("SSAO set-up");
}

void SsaoPass::run(const GBuffer& g, const glm::mat4& clip_from_world, const RenderSettings& s,
                   GLuint empty_vao) {
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glViewport(0, 0, width_, height_);
  glBindVertexArray(empty_vao);
  GLuint p = program_.get();
  glBindFramebuffer(GL_FRAMEBUFFER, raw_fbo_.get());
  glUseProgram(p);
  set_uniform(p, "u_kernel_size", kernel_size_);
  set_uniform(p, "u_radius", static_cast<float>(s.ssao_radius));
  set_uniform(p, "u_bias", static_cast<float>(s.ssao_bias));
  set_uniform(p, "u_clip_from_world", clip_from_world);
  set_uniform(p, "u_world_from_clip", glm::inverse(clip_from_world));
  glProgramUniform2f(p, glGetUniformLocation(p, "u_viewport"), static_cast<float>(width_),
                     static_cast<float>(height_));
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, kernel_.get());
  glBindTextureUnit(0, g.depth.get());
  glBindTextureUnit(1, g.surface_normal.get());
  glBindTextureUnit(2, noise_.get());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindFramebuffer(GL_FRAMEBUFFER, blurred_fbo_.get());
  glUseProgram(blur_program_.get());
  set_uniform(blur_program_.get(), "u_size", s.ssao_blur);
  glBindTextureUnit(0, raw_.get());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, 0);
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("SSAO pass");
}

// ---- scattering -----------------------------------------------------------------------

ScatterPass::ScatterPass(int width, int height) {
  hdr_ = make_texture_2d(GL_RGBA16F, width, height);
  fbo_ = make_framebuffer();
  glNamedFramebufferTexture(fbo_.get(), GL_COLOR_ATTACHMENT0, hdr_.get(), 0);
  glNamedFramebufferDrawBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  glNamedFramebufferReadBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  if (glCheckNamedFramebufferStatus(fbo_.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw InternalError("the scattering framebuffer is incomplete");
  occlusion_ = make_texture_2d(GL_RGBA16F, width, height);
  glTextureParameteri(occlusion_.get(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_BORDER);
  glTextureParameteri(occlusion_.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_BORDER);
  const float black[4] = {0, 0, 0, 0};
  glTextureParameterfv(occlusion_.get(), GL_TEXTURE_BORDER_COLOR, black);
  occlusion_fbo_ = make_framebuffer();
  glNamedFramebufferTexture(occlusion_fbo_.get(), GL_COLOR_ATTACHMENT0, occlusion_.get(), 0);
  glNamedFramebufferDrawBuffer(occlusion_fbo_.get(), GL_COLOR_ATTACHMENT0);
  if (glCheckNamedFramebufferStatus(occlusion_fbo_.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw InternalError("the scattering occlusion framebuffer is incomplete");
  program_ = make_program("fullscreen.vert", "scatter.frag");
  occlusion_program_ = make_program("fullscreen.vert", "occlusion.frag");
}

void ScatterPass::run(GLuint hdr, const GBuffer& g, const glm::vec2& sun_pixel,
                      const RenderSettings& s, GLuint empty_vao) {
  glViewport(0, 0, g.width, g.height);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glBindVertexArray(empty_vao);
  glBindFramebuffer(GL_FRAMEBUFFER, occlusion_fbo_.get());
  glUseProgram(occlusion_program_.get());
  set_uniform(occlusion_program_.get(), "u_max_brightness", static_cast<float>(s.scatter_max_brightness));
  glBindTextureUnit(0, hdr);
  glBindTextureUnit(1, g.depth.get());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  GLuint p = program_.get();
  glUseProgram(p);
  glProgramUniform2f(p, glGetUniformLocation(p, "u_sun"), sun_pixel.x, sun_pixel.y);
  set_uniform(p, "u_samples", s.scatter_samples);
  set_uniform(p, "u_density", static_cast<float>(s.scatter_density));
  set_uniform(p, "u_decay", static_cast<float>(s.scatter_decay));
  set_uniform(p, "u_exposure", static_cast<float>(s.scatter_exposure));
  glBindTextureUnit(0, hdr);
  glBindTextureUnit(1, occlusion_.get());
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("scattering pass");
}

// ---- tone mapping ---------------------------------------------------------------------

TonemapPass::TonemapPass(int width, int height) : width_(width), height_(height) {
  ldr_ = make_texture_2d(GL_RGBA8, width, height);
  fbo_ = make_framebuffer();
  glNamedFramebufferTexture(fbo_.get(), GL_COLOR_ATTACHMENT0, ldr_.get(), 0);
  glNamedFramebufferDrawBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  glNamedFramebufferReadBuffer(fbo_.get(), GL_COLOR_ATTACHMENT0);
  if (glCheckNamedFramebufferStatus(fbo_.get(), GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw InternalError("the tone-mapping framebuffer is incomplete");
  program_ = make_program("fullscreen.vert", "tonemap.frag");
}

void TonemapPass::run(GLuint hdr, const RenderSettings& s, GLuint empty_vao) {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.get());
  glViewport(0, 0, width_, height_);
  glDisable(GL_DEPTH_TEST);
  glDisable(GL_CULL_FACE);
  glUseProgram(program_.get());
  set_uniform(program_.get(), "u_exposure", static_cast<float>(s.exposure));
  set_uniform(program_.get(), "u_gamma", static_cast<float>(s.gamma));
  glBindTextureUnit(0, hdr);
  glBindVertexArray(empty_vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glBindVertexArray(0);
  glEnable(GL_CULL_FACE);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  check_gl("tone-mapping pass");
}

}  // namespace sylva::render
