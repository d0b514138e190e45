#include "stages/render/renderer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "pipeline/core/error.h"
#include "stages/render/materials.h"
#include "stages/render/passes.h"

namespace sylva::render {

// ---- settings -------------------------------------------------------------------------

RenderSettings RenderSettings::from(const RenderParams& p) {
  if (!(p.near < p.far))
    throw InputError(SourceLoc{"render.near", 0, 0}, "'render.near' (" + std::to_string(p.near) +
                                                          ") must be below 'render.far' (" +
                                                          std::to_string(p.far) + ")");
  if (glm::length(p.sun_direction) < 1e-9)
    throw InputError(SourceLoc{"render.sun_direction", 0, 0}, "'render.sun_direction' must not be zero");
  const bool high = p.quality == "high";
  RenderSettings s;
  s.width = p.width, s.height = p.height;
  s.fov = p.fov, s.near = p.near, s.far = p.far;
  // per cascade, re-rendered in every frame whose view moved: llvmpipe's cost is mostly the
  // alpha-tested leaves' fragments, a quarter per halving (BENCHMARKS.md)
  s.shadow_map_size = p.shadow_map_size > 0 ? p.shadow_map_size : (high ? 2048 : 1024);
  s.shadow_bias = p.shadow_bias;
  s.shadow_lod = high ? 0 : 1;
  s.shadow_cascades = p.shadow_cascades > 0 ? p.shadow_cascades : (high ? 3 : 2);
  s.shadow_distance = p.shadow_distance > 0 ? p.shadow_distance : (high ? 200 : 120);
  s.shadow_split_lambda = p.shadow_split_lambda;
  if (s.shadow_cascades > kMaxShadowCascades)
    throw InputError(SourceLoc{"render.shadow_cascades", 0, 0},
                     "'render.shadow_cascades' (" + std::to_string(s.shadow_cascades) +
                         ") exceeds the supported maximum of " + std::to_string(kMaxShadowCascades));
  if (!(s.shadow_distance > p.near))
    throw InputError(SourceLoc{"render.shadow_distance", 0, 0},
                     "'render.shadow_distance' (" + std::to_string(s.shadow_distance) +
                         ") must be beyond 'render.near' (" + std::to_string(p.near) + ")");
  // low = the paper's low quality: every tree drawn with its low LOD. high: 30 m, where the
  // quadtree's node LOD of the 1 ha default scene already switched its trees to LOD 1 (τ 1.5 ×
  // its 12.5 m level-3 nodes, 19-38 m); the node LOD scales with the leaf width, which grows
  // with the forest, so at 60 m a 1 km² frame drew 34 trees at LOD 0 where a 1 ha one drew
  // 13, and 19-37 % more triangles (the 1 ha frames: 8-14 % fewer, side by side the same).
  s.lod_distance = p.lod_distance > 0 ? p.lod_distance : (high ? 30 : 0);
  s.cover_distance = p.cover_distance > 0 ? p.cover_distance : (high ? 60 : 25);
  // low: most of a frame's triangles are trees at LOD 1 beyond 40 m, which the far LOD
  // (merged leaf cards, ≤ 10 % of LOD 0) draws at a fraction of the vertex work, which
  // llvmpipe does on one thread. high: 75 m, where the quadtree's node LOD of the 1 ha
  // default scene reaches LOD 2 (τ 1.5 × its 50 m level-1 nodes). The node LOD scales with
  // the leaf width, which grows with the forest (15.6 m at 1 km², LOD 2 only beyond ~190 m),
  // so without a distance of its own a larger forest drew the same trees at the same
  // distance finer: a 1 km² frame drew 17 M triangles where a 1 ha one drew 3.3 M.
  s.far_lod_distance = p.far_lod_distance > 0 ? p.far_lod_distance : (high ? 75 : 40);
  // Beyond the LOD 2 ring a leaf card is a pixel or two but a tree still costs up to 50 k
  // triangles: in a forest larger than the view (1 km², 100 km²) the trees from 75 m to the
  // far plane were most of a frame's 14-21 M triangles. Their crown impostor (an envelope of
  // the leaf cloud, pipeline/scene/far_lod.h) draws them in ≤ 104. At 130 m the envelopes
  // showed as smooth green walls between the far trunks; at 200 m (high) side by side with
  // LOD 2 they are hard to tell apart, and the 1 km² frames drew 5.7-9.1 M triangles.
  s.impostor_distance = p.impostor_distance > 0 ? p.impostor_distance : (high ? 200 : 120);
  s.cover_tint = p.cover_tint;
  s.terrain_haze = p.terrain_haze;
  s.exposure = p.exposure, s.gamma = p.gamma, s.ambient = p.ambient;
  s.specular_power = p.specular_power;
  s.sun_direction = glm::normalize(p.sun_direction);
  s.sun_colour = p.sun_colour;
  s.sky_strength = p.sky_strength;
  s.sky_resolution = p.sky_resolution > 0 ? p.sky_resolution : (high ? 512 : 256);
  auto on = [&](const std::string& v, bool preset) { return v == "auto" ? preset : v == "true"; };
  // low trades two texture costs that llvmpipe pays per fragment for a small loss of detail:
  // normal maps (one more look-up per textured fragment) and trilinear filtering (two mip
  // levels per look-up). Ground truth (depth, surface normals, ids) is unaffected.
  s.normal_maps = on(p.normal_maps, high);
  s.trilinear = p.texture_filter == "auto" ? high : p.texture_filter == "trilinear";
  // presets: low switches the two costly screen-space effects off; translucency is one term
  s.ssao = on(p.ssao.enabled, high);
  s.ssao_kernel = p.ssao.kernel_size > 0 ? p.ssao.kernel_size : (high ? 32 : 16);
  if (s.ssao_kernel > kMaxSsaoKernel)
    throw InputError(SourceLoc{"render.ssao.kernel_size", 0, 0},
                     "'render.ssao.kernel_size' (" + std::to_string(s.ssao_kernel) +
                         ") exceeds the supported maximum of " + std::to_string(kMaxSsaoKernel));
  s.ssao_radius = p.ssao.radius, s.ssao_bias = p.ssao.bias, s.ssao_blur = p.ssao.blur;
  s.translucency = on(p.translucency.enabled, true);
  s.translucency_factor = p.translucency.factor;
  s.scattering = on(p.scattering.enabled, high);
  s.scatter_samples = p.scattering.samples > 0 ? p.scattering.samples : (high ? 100 : 50);
  if (s.scatter_samples > kMaxScatterSamples)
    throw InputError(SourceLoc{"render.scattering.samples", 0, 0},
                     "'render.scattering.samples' (" + std::to_string(s.scatter_samples) +
                         ") exceeds the supported maximum of " + std::to_string(kMaxScatterSamples));
  s.scatter_density = p.scattering.density, s.scatter_decay = p.scattering.decay;
  s.scatter_exposure = p.scattering.exposure;
  s.scatter_max_brightness = p.scattering.max_brightness;
  s.sun_from_hdri = p.sun.from_hdri;
  s.memory_budget_bytes = static_cast<uint64_t>(p.memory_budget_mb * 1048576.0);
  return s;
}

// ---- visibility -----------------------------------------------------------------------

float cover_fade(double distance, double cover_distance) {
  const double start = 0.8 * cover_distance;
  if (distance <= start) return 1.0f;
  if (distance >= cover_distance) return 0.0f;
  const double t = (cover_distance - distance) / (cover_distance - start);
  return static_cast<float>(t * t * (3 - 2 * t));
}

namespace {

struct Frustum {
  glm::dvec4 planes[6];  // inside: dot(plane, (p, 1)) >= 0, normalised
  explicit Frustum(const glm::dmat4& m) {
    auto row = [&](int r) { return glm::dvec4(m[0][r], m[1][r], m[2][r], m[3][r]); };
    // reversed Z in [0, 1]: far is d >= 0 (row 2), near is d <= 1 (row 3 - row 2)
    planes[0] = row(3) + row(0);
    planes[1] = row(3) - row(0);
    planes[2] = row(3) + row(1);
    planes[3] = row(3) - row(1);
    planes[4] = row(2);
    planes[5] = row(3) - row(2);
    for (auto& p : planes) p /= glm::length(glm::dvec3(p));
  }
  bool sphere_visible(const glm::dvec3& c, double r) const {
    for (const auto& p : planes)
      if (glm::dot(glm::dvec3(p), c) + p.w < -r) return false;
    return true;
  }
};

double max_scale(const glm::mat4& m) {
  return std::sqrt(std::max({glm::dot(glm::vec3(m[0]), glm::vec3(m[0])),
                             glm::dot(glm::vec3(m[1]), glm::vec3(m[1])),
                             glm::dot(glm::vec3(m[2]), glm::vec3(m[2]))}));
}

}  // namespace

namespace scene_frustum {
// Planes of an OpenGL-convention clip volume (-w <= x, y, z <= w), normals inwards.
struct Planes {
  glm::dvec4 planes[6];
  explicit Planes(const glm::dmat4& m) {
    auto row = [&](int r) { return glm::dvec4(m[0][r], m[1][r], m[2][r], m[3][r]); };
    for (int k = 0; k < 3; ++k) {
      planes[2 * k] = row(3) + row(k);
      planes[2 * k + 1] = row(3) - row(k);
    }
    for (auto& p : planes) p /= glm::length(glm::dvec3(p));
  }
  bool sphere_visible(const glm::dvec3& c, double r) const {
    for (const auto& p : planes)
      if (glm::dot(glm::dvec3(p), c) + p.w < -r) return false;
    return true;
  }
};
}  // namespace scene_frustum

void InstanceVisibility::select(const RenderScene& scene, const CameraView& view,
                                const RenderSettings& s, DrawList& out) {
  out.clear();
  Frustum frustum(view.clip_from_world);
  const glm::dvec3 eye = view.pose.position;
  for (const DrawBatch& b : scene.batches) {
    const size_t lods = b.lods.size();
    if (buckets_.size() < lods) buckets_.resize(lods);
    for (size_t l = 0; l < lods; ++l) buckets_[l].clear();
    const MeshBounds& mb = scene.meshes[b.lods[0]].bounds;
    const glm::vec3 centre = mb.centre();
    const double radius = mb.radius();
    for (size_t i = 0; i < b.world_from_object.size(); ++i) {
      const glm::mat4& m = b.world_from_object[i];
      glm::dvec3 c(m * glm::vec4(centre, 1));
      double r = radius * max_scale(m);
      if (!frustum.sphere_visible(c, r)) continue;
      double dist = std::max(0.0, glm::length(c - eye) - r);
      size_t lod = 0;
      glm::mat4 placed = m;
      if (b.kind == BatchKind::kCover) {
        if (dist > s.cover_distance) continue;
        const float fade = cover_fade(glm::length(glm::dvec3(m[3]) - eye), s.cover_distance);
        if (fade <= 0) continue;
        if (fade < 1) placed = m * glm::scale(glm::mat4(1), glm::vec3(fade));
      }
      if (b.kind != BatchKind::kTerrain && dist > s.lod_distance) lod = 1;
      if (b.kind == BatchKind::kTree && dist > s.far_lod_distance) lod = 2;
      lod = std::min(lod, lods - 1);
      buckets_[lod].push_back({placed, b.instance_ids[i], {0, 0, 0}});
    }
    for (size_t l = 0; l < lods; ++l) {
      if (buckets_[l].empty()) continue;
      out.draws.push_back({b.lods[l], static_cast<uint32_t>(out.instances.size()),
                           static_cast<uint32_t>(buckets_[l].size())});
      out.instances.insert(out.instances.end(), buckets_[l].begin(), buckets_[l].end());
    }
  }
}

void select_shadow_casters(const RenderScene& scene, int lod, DrawList& out,
                           const ShadowCascade* cascade) {
  out.clear();
  std::optional<scene_frustum::Planes> volume;
  if (cascade) volume.emplace(cascade->cull_from_world);
  for (const DrawBatch& b : scene.batches) {
    if (!b.casts_shadow || b.instance_ids.empty()) continue;
    size_t l = std::min(static_cast<size_t>(std::max(lod, 0)), b.lods.size() - 1);
    const MeshBounds& mb = scene.meshes[b.lods[0]].bounds;
    const glm::vec3 centre = mb.centre();
    const double radius = mb.radius();
    const uint32_t first = static_cast<uint32_t>(out.instances.size());
    for (size_t i = 0; i < b.instance_ids.size(); ++i) {
      const glm::mat4& m = b.world_from_object[i];
      if (volume) {
        const glm::dvec3 c(m * glm::vec4(centre, 1));
        const double r = radius * max_scale(m);
        if (!volume->sphere_visible(c, r) || !cascade->may_shade(c, r)) continue;
      }
      out.instances.push_back({m, b.instance_ids[i], {0, 0, 0}});
    }
    const uint32_t count = static_cast<uint32_t>(out.instances.size()) - first;
    if (count > 0) out.draws.push_back({b.lods[l], first, count});
  }
}

bool draws_part(DrawParts parts, SemanticClass cls, bool has_foliage) {
  switch (parts) {
    case DrawParts::kAll: return true;
    case DrawParts::kFoliage: return !has_foliage || cls == SemanticClass::kLeaves;
    case DrawParts::kImpostorTrunk: return has_foliage && cls != SemanticClass::kLeaves;
  }
  return true;
}

void Visibility::select_casters(const RenderScene& scene, const ShadowCascade& cascade, int lod,
                                DrawList& out) {
  select_shadow_casters(scene, lod, out, &cascade);
}

// ---- cascaded shadow maps -------------------------------------------------------------

std::vector<ShadowCascade> fit_cascades(const CameraView& view, const RenderSettings& s,
                                        const glm::dvec3& scene_min, const glm::dvec3& scene_max) {
  std::vector<ShadowCascade> out;
  const int n = s.shadow_map_size > 0 ? std::clamp(s.shadow_cascades, 0, kMaxShadowCascades) : 0;
  if (n == 0) return out;
  // split depths (the practical split scheme)
  const double z0 = view.near, z_end = std::max(std::min(view.far, s.shadow_distance), z0 * 1.001);
  const double lambda = std::clamp(s.shadow_split_lambda, 0.0, 1.0);
  std::vector<double> split(static_cast<size_t>(n) + 1);
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    split[i] = lambda * z0 * std::pow(z_end / z0, t) + (1 - lambda) * (z0 + (z_end - z0) * t);
  }
  split[0] = z0, split[n] = z_end;
  // The frustum's corner rays: a point at depth z on a corner ray lies z·k from the axis.
  const double tx = 1 / view.clip_from_camera[0][0], ty = 1 / view.clip_from_camera[1][1];
  const double k2 = tx * tx + ty * ty;
  const glm::dmat4 world_from_camera = glm::inverse(view.camera_from_world);
  const glm::dvec3 eye(world_from_camera[3]);
  const glm::dvec3 forward = -glm::normalize(glm::dvec3(world_from_camera[2]));
  // light axes: fixed by the sun alone, so that the texel grid is the same in every frame
  const glm::dvec3 d = glm::normalize(s.sun_direction);  // towards the sun
  const glm::dvec3 up_ref = std::abs(d.y) > 0.99 ? glm::dvec3(0, 0, 1) : glm::dvec3(0, 1, 0);
  const glm::dvec3 ax = glm::normalize(glm::cross(-d, up_ref)), ay = glm::cross(ax, -d);
  // Casters lie below the scene's top: along the sun from a receiver at height y they reach
  // (top - y) / d.y further towards it (a sun near the horizon is bounded by the scene box).
  const double dy = std::max(d.y, 0.05);
  // the scene box in light space
  glm::dvec3 scene_lo(std::numeric_limits<double>::infinity()), scene_hi(-std::numeric_limits<double>::infinity());
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 corner((c & 1) ? scene_max.x : scene_min.x, (c & 2) ? scene_max.y : scene_min.y,
                            (c & 4) ? scene_max.z : scene_min.z);
    const glm::dvec3 l(glm::dot(corner, ax), glm::dot(corner, ay), glm::dot(corner, d));
    scene_lo = glm::min(scene_lo, l), scene_hi = glm::max(scene_hi, l);
  }
  const double scene_towards_sun = scene_hi.z;
  const double slant = glm::length(d - glm::dvec3(0, 1, 0) / dy);
  // two texels of margin on each side: the PCF kernel reads one beyond its centre and the
  // normal offset shifts it by 1.5 (the scene's box, which is not snapped); a snapped box
  // also holds the sphere half a cell off its centre
  const double size = static_cast<double>(s.shadow_map_size);
  const double margin = size / std::max(size - 4, 1.0);
  const double cell = std::max(1.0, std::floor(size / kCascadeCellShare));  // texels
  const double snapped_margin = size / std::max(size - 4 - cell, 1.0);
  const double scene_half = 0.5 * std::max(scene_hi.x - scene_lo.x, scene_hi.y - scene_lo.y) * margin;
  // rows: x = (p·ax - cx)/r, y = (p·ay - cy)/r, depth = (z_near - p·d)/(z_near - z_far)
  auto set_box = [&](ShadowCascade& sc, double cx, double cy, double z_near, double z_far) {
    sc.texel = 2 * sc.radius / size;
    sc.texel_rect = sc.slack_rect = glm::ivec4(0, 0, s.shadow_map_size, s.shadow_map_size);
    sc.depth_range = z_near - z_far;
    sc.centre = ax * cx + ay * cy + d * (0.5 * (z_near + z_far));
    glm::dmat4 m(0.0);
    for (int i = 0; i < 3; ++i) {
      m[i][0] = ax[i] / sc.radius;
      m[i][1] = ay[i] / sc.radius;
      m[i][2] = -d[i] / sc.depth_range;
    }
    m[3] = glm::dvec4(-cx / sc.radius, -cy / sc.radius, z_near / sc.depth_range, 1.0);
    sc.light_from_world = m;
    // OpenGL clip depth: 2·depth - 1
    glm::dmat4 gl = m;
    for (int i = 0; i < 4; ++i) gl[i][2] = 2 * m[i][2] - (i == 3 ? 1.0 : 0.0);
    sc.cull_from_world = gl;
  };
  // ShadowCascade::caster_planes of the slice [lo, hi] of view depth, dilated by 4 texels.
  const glm::dvec3 right = glm::normalize(glm::dvec3(world_from_camera[0]));
  const glm::dvec3 up = glm::normalize(glm::dvec3(world_from_camera[1]));
  auto cull_receivers = [&](ShadowCascade& sc, double lo, double hi, double cx, double cy) {
    // plus half a percent of the depth for the receivers' positions, which the lighting pass
    // reconstructs from the depth buffer in single precision
    const double reach = sc.reach = 4 * sc.texel + 0.005 * hi;
    sc.cell = cell * sc.texel;
    std::array<glm::dvec3, 8>& corner = sc.corners;
    glm::dvec3 mid(0);
    for (int k = 0; k < 8; ++k) {
      const double z = (k & 4) ? hi : lo;
      corner[k] = eye + forward * z + right * (((k & 1) ? tx : -tx) * z) + up * (((k & 2) ? ty : -ty) * z);
      mid += corner[k] / 8.0;
    }
    std::vector<glm::dvec4> planes;
    auto add = [&](glm::dvec3 nrm, const glm::dvec3& on) {
      const double len = glm::length(nrm);
      if (!(len > 1e-12)) return;
      nrm /= len;
      if (glm::dot(nrm, mid - on) < 0) nrm = -nrm;  // inwards
      planes.emplace_back(nrm, -glm::dot(nrm, on) + reach);
    };
    // the slice's faces that turn away from the sun: near, far, left, right, bottom, top
    // (each spanned by two edges of the slice)
    const int faces[6][3] = {{0, 1, 2}, {4, 6, 5}, {0, 2, 4}, {1, 5, 3}, {0, 4, 1}, {2, 3, 6}};
    const size_t before = planes.size();
    for (const auto& f : faces) {
      const glm::dvec3 nrm = glm::cross(corner[f[1]] - corner[f[0]], corner[f[2]] - corner[f[0]]);
      add(nrm, corner[f[0]]);
      if (planes.size() > before && glm::dot(glm::dvec3(planes.back()), d) < 0) planes.pop_back();
    }
    // the convex hull of the corners seen along the sun (Andrew's monotone chain)
    std::vector<glm::dvec2> p(8);
    for (int k = 0; k < 8; ++k) p[k] = {glm::dot(corner[k], ax), glm::dot(corner[k], ay)};
    std::sort(p.begin(), p.end(), [](const glm::dvec2& a, const glm::dvec2& b) {
      return a.x < b.x || (a.x == b.x && a.y < b.y);
    });
    auto turn = [](const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
      return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
    };
    std::vector<glm::dvec2> hull(16);
    size_t h = 0;
    for (int k = 0; k < 8; ++k) {
      while (h >= 2 && turn(hull[h - 2], hull[h - 1], p[k]) <= 0) --h;
      hull[h++] = p[k];
    }
    for (int k = 6, lower = static_cast<int>(h) + 1; k >= 0; --k) {
      while (static_cast<int>(h) >= lower && turn(hull[h - 2], hull[h - 1], p[k]) <= 0) --h;
      hull[h++] = p[k];
    }
    hull.resize(h > 0 ? h - 1 : 0);
    glm::dvec2 lo2(std::numeric_limits<double>::infinity()), hi2(-std::numeric_limits<double>::infinity());
    for (size_t k = 0; k < hull.size(); ++k) {
      const glm::dvec2 e = hull[(k + 1) % hull.size()] - hull[k];
      const glm::dvec2 n2(-e.y, e.x);
      const glm::dvec3 nrm = ax * n2.x + ay * n2.y;
      const glm::dvec3 on = ax * hull[k].x + ay * hull[k].y;
      add(nrm, on);
      lo2 = glm::min(lo2, hull[k]), hi2 = glm::max(hi2, hull[k]);
    }
    sc.caster_planes = std::move(planes);
    // the texels a receiver can read: the hull's rectangle, dilated by the reach
    auto texel_of = [&](double v, double c) { return ((v - c) / sc.radius * 0.5 + 0.5) * size; };
    auto clamp_texel = [&](double t) { return static_cast<int>(std::clamp(t, 0.0, size)); };
    auto rect = [&](double pad) {
      return glm::ivec4(clamp_texel(std::floor(texel_of(lo2.x, cx) - pad)),
                        clamp_texel(std::floor(texel_of(lo2.y, cy) - pad)),
                        clamp_texel(std::ceil(texel_of(hi2.x, cx) + pad)),
                        clamp_texel(std::ceil(texel_of(hi2.y, cy) + pad)));
    };
    if (!hull.empty()) sc.texel_rect = rect(reach / sc.texel), sc.slack_rect = rect(reach / sc.texel + cell);
  };
  for (int c = 0; c < n; ++c) {
    ShadowCascade sc;
    sc.near = split[c], sc.far = split[c + 1];
    // the sphere also encloses the band before the slice where the previous cascade blends
    // into this one
    const double lo = c == 0 ? sc.near : sc.near - kCascadeBlend * (split[c] - split[c - 1]);
    const double hi = sc.far;
    // minimal sphere centred on the axis through the near and far rectangles' corners
    const double zc = std::min(hi, 0.5 * (hi + lo) * (1 + k2));
    const double fit = std::max(std::sqrt((zc - lo) * (zc - lo) + lo * lo * k2),
                                std::sqrt((hi - zc) * (hi - zc) + hi * hi * k2));
    sc.radius = fit * snapped_margin;
    if (scene_half > 0 && scene_half <= sc.radius) {
      // The whole scene fits into the sphere's box: the scene's own box instead, with finer
      // texels and independent of the camera, so its map is rendered once (the far cascade of
      // a small scene). Receivers below the scene (the terrain apron) keep a scene's depth.
      sc.radius = scene_half, sc.fits_scene = true;
      set_box(sc, 0.5 * (scene_lo.x + scene_hi.x), 0.5 * (scene_lo.y + scene_hi.y),
              scene_hi.z + 2 * scene_half / size, scene_lo.z - 2 * scene_half);
      out.push_back(sc);
      continue;
    }
    sc.texel = 2 * sc.radius / size;
    // snap the centre to the cell grid (whole texels) in light space
    const glm::dvec3 centre = eye + forward * zc;
    const double step = cell * sc.texel;
    const double cx = std::round(glm::dot(centre, ax) / step) * step;
    const double cy = std::round(glm::dot(centre, ay) / step) * step;
    const double cz = glm::dot(centre, d);
    const double centre_y = (ax * cx + ay * cy + d * cz).y;
    // depth range: from the sphere's far side to the highest caster that can shade it, both
    // quantised so that small moves keep the same box
    const double q = sc.radius / 4;
    const double reach = cz + (scene_max.y - centre_y) / dy + sc.radius * slant;
    const double top = std::max(cz + sc.radius, std::min(reach, scene_towards_sun));
    const double z_far = std::floor((cz - sc.radius) / q) * q;
    const double z_near = std::max(std::ceil(top / q) * q, z_far + q);
    set_box(sc, cx, cy, z_near, z_far);
    cull_receivers(sc, lo, hi, cx, cy);
    out.push_back(sc);
  }
  return out;
}

// ---- ground tint ----------------------------------------------------------------------

namespace {

float srgb_to_linear(uint8_t v) {
  const float c = static_cast<float>(v) / 255.0f;
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

// The colour the ground cover gives the ground seen from afar: the mean linear albedo of the
// billboard cover (grass, ferns) at LOD 0, each primitive weighted by its instances, card
// area and mean coverage (alpha), darkened as a dense field is (below). Zero weight (no such
// cover): returns false.
bool ground_cover_colour(const RenderScene& scene, glm::vec3& colour) {
  glm::dvec3 sum(0);
  double weight = 0;
  for (const DrawBatch& b : scene.batches) {
    if (b.kind != BatchKind::kCover || b.instance_ids.size() + b.streamed_instances == 0) continue;
    const RenderMesh& rm = scene.meshes[b.lods[0]];
    for (size_t k = 0; k < rm.mesh.primitives.size() && k < rm.materials.size(); ++k) {
      const Material& mat = rm.materials[k];
      if (mat.cls != SemanticClass::kGrass && mat.cls != SemanticClass::kFern) continue;
      const MeshPrimitive& p = rm.mesh.primitives[k];
      double area = 0;
      for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
        const glm::vec3 &a = p.positions[p.indices[t]], &bb = p.positions[p.indices[t + 1]],
                        &c = p.positions[p.indices[t + 2]];
        area += 0.5 * glm::length(glm::cross(bb - a, c - a));
      }
      glm::dvec3 texel(1);
      double coverage = 1;
      TextureImage builtin;
      const TextureImage* img = nullptr;
      if (mat.layer >= 0) {
        img = &scene.layers[static_cast<size_t>(mat.layer)].albedo;
      } else if (mat.texture != BuiltinTexture::kNone) {
        builtin = builtin_albedo(mat.texture, 64);
        img = &builtin;
      }
      if (img && img->size > 0) {
        glm::dvec3 s(0);
        double a_sum = 0;
        const size_t n = static_cast<size_t>(img->size) * static_cast<size_t>(img->size);
        for (size_t i = 0; i < n; ++i) {
          const uint8_t* px = &img->rgba[4 * i];
          const double a = px[3] / 255.0;
          s += a * glm::dvec3(srgb_to_linear(px[0]), srgb_to_linear(px[1]), srgb_to_linear(px[2]));
          a_sum += a;
        }
        if (a_sum <= 0) continue;
        texel = s / a_sum;
        coverage = a_sum / static_cast<double>(n);
      }
      const double w = static_cast<double>(b.instance_ids.size() + b.streamed_instances) * area * coverage;
      sum += w * glm::dvec3(mat.albedo) * texel;
      weight += w;
    }
  }
  if (!(weight > 0)) return false;
  // A field of cards seen from afar is darker than one card: the cards shade each other and
  // face the sun at grazing angles, while the terrain under the tint faces up. A third of the
  // mean albedo matches the drawn cover of the default scene at the hand-over distance.
  constexpr double kCanopyDarkening = 0.35;
  colour = glm::vec3(kCanopyDarkening * sum / weight);
  return true;
}

}  // namespace

// ---- renderer -------------------------------------------------------------------------

namespace {
double process_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

struct Renderer::Impl {
  PassTimes last_frame;  // the counts of the last frame (and its times when timed)
  RenderSettings settings;
  const RenderScene& scene;
  GpuScene gpu;
  GBuffer gbuffer;
  ShadowPass shadow;
  GeometryPass geometry;
  SkyCube sky;
  LightingPass lighting;
  TonemapPass tonemap;
  std::unique_ptr<SsaoPass> ssao;        // when settings.ssao
  std::unique_ptr<ScatterPass> scatter;  // when settings.scattering
  VertexArray empty_vao;
  InstanceVisibility default_visibility;
  Visibility* visibility;
  DrawList list;
  // Cascaded shadow maps: the last frame's cascades, and the light box each map layer holds
  // (an empty optional: not rendered yet).
  std::vector<ShadowCascade> cascades;
  std::vector<std::optional<ShadowCascade>> layer_box;
  GroundTint tint;  // strength 0 when the scene has no billboard cover or the tint is off
  glm::vec4 terrain_edge{-1e30f, -1e30f, 1e30f, 1e30f};  // the ground's square, if it has one
  // readback staging, reused every frame
  std::vector<uint16_t> hdr_rows, normal_rows;
  std::vector<uint32_t> id_rows;
  std::vector<float> depth_rows;
  std::vector<uint8_t> ldr_rows;

  Impl(const RenderSettings& s, const RenderScene& sc, const EquirectImage& sky_image, Visibility* v)
      : settings(s), scene(sc), gpu(sc, s.trilinear, v), gbuffer(s.width, s.height), shadow(s.shadow_map_size, std::max(1, s.shadow_cascades)),
        sky(sky_image, s.sky_resolution), lighting(s.width, s.height), tonemap(s.width, s.height),
        empty_vao(make_vertex_array()), visibility(v ? v : &default_visibility) {
    if (s.ssao) ssao = std::make_unique<SsaoPass>(s.width, s.height, s.ssao_kernel);
    if (s.scattering) scatter = std::make_unique<ScatterPass>(s.width, s.height);
    const Heightfield& g = sc.ground;
    if (g.nx >= 2 && g.nz >= 2)
      terrain_edge = glm::vec4(g.x0, g.z0, g.x0 + (g.nx - 1) * g.dx, g.z0 + (g.nz - 1) * g.dz);
    if (s.cover_tint > 0 && ground_cover_colour(sc, tint.colour)) {
      tint.strength = static_cast<float>(s.cover_tint);
      tint.start = static_cast<float>(0.6 * s.cover_distance);
      tint.end = static_cast<float>(s.cover_distance);
      tint.edge = terrain_edge;
    }
    layer_box.resize(static_cast<size_t>(std::max(1, s.shadow_cascades)));
  }

  // The shadow pass: fits the cascades to `view` and re-renders each whose layer does not
  // serve it (ShadowCascade::serves: a fixed camera, a walking one for some frames, or a far
  // cascade that holds the whole scene pays nothing; the sun is static). Cascade c draws its casters at LOD shadow_lod + c
  // (clamped per model): the default scene's trees have about a fifth of LOD 0's triangles at
  // LOD 1 and a twentieth at LOD 2, and the further cascades' texels are centimetres to
  // decimetres wide. (The first cascade keeps the view's LOD: leaves shaded by a coarser
  // stand-in of themselves show dark blotches.)
  void render_shadows(const CameraView& view, PassTimes& pt, bool timed) {
    cascades = fit_cascades(view, settings, glm::dvec3(scene.bounds_min), glm::dvec3(scene.bounds_max));
    for (size_t c = 0; c < cascades.size(); ++c) {
      if (layer_box[c] && layer_box[c]->serves(cascades[c])) continue;
      // a camera that moved by at most a cell since this layer was drawn walks: the map is
      // drawn for its next frames too (ShadowCascade::slack)
      ShadowCascade sc = cascades[c];
      if (layer_box[c] && layer_box[c]->next_to(sc)) sc.slack = sc.cell;
      const auto t0 = std::chrono::steady_clock::now();
      const double cpu0 = timed ? process_cpu_ms() : 0;
      visibility->select_casters(scene, sc, settings.shadow_lod + static_cast<int>(c), list);
      const uint64_t tris = shadow.run(gpu, list, glm::mat4(sc.light_from_world), static_cast<int>(c), sc.drawn_rect());
      pt.shadow_triangles += tris;
      pt.shadow_cascade_triangles[c] = tris;
      if (timed) {
        glFinish();
        pt.shadow_cascade_ms[c] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        pt.shadow_cascade_cpu_ms[c] = process_cpu_ms() - cpu0;
      }
      ++pt.shadow_cascades_drawn;
      layer_box[c] = sc;
    }
  }
};

Renderer::Renderer(const RenderSettings& settings, const RenderScene& scene, const EquirectImage& sky,
                   Visibility* visibility) {
  glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE);
  glFrontFace(GL_CCW);
  glCullFace(GL_BACK);
  glEnable(GL_CULL_FACE);
  impl_ = std::make_unique<Impl>(settings, scene, sky, visibility);
  check_gl("renderer set-up");
}

Renderer::~Renderer() = default;

const RenderSettings& Renderer::settings() const { return impl_->settings; }
uint64_t Renderer::gpu_resident_bytes() const { return impl_->gpu.resident_bytes(); }
glm::mat4 Renderer::light_from_world() const {
  return impl_->cascades.empty() ? glm::mat4(1) : glm::mat4(impl_->cascades[0].light_from_world);
}
const std::vector<ShadowCascade>& Renderer::shadow_cascades() const { return impl_->cascades; }
const PassTimes& Renderer::last_frame() const { return impl_->last_frame; }

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

template <class T>
void flip_rows(const std::vector<T>& src, std::vector<T>& dst, int width, int height, int channels) {
  const size_t row = static_cast<size_t>(width) * channels;
  dst.resize(row * height);
  for (int y = 0; y < height; ++y)
    std::memcpy(&dst[row * y], &src[row * (height - 1 - y)], row * sizeof(T));
}
}  // namespace

void Renderer::render(const CameraView& view, FrameImage& out, PassTimes* times) {
  Impl& im = *impl_;
  const RenderSettings& s = im.settings;
  SYLVA_CHECK_EQ(view.width, s.width);
  SYLVA_CHECK_EQ(view.height, s.height);
  const bool timed = times != nullptr;
  auto start = Clock::now();
  auto t = start;
  auto lap = [&](double* slot) {
    if (!timed) return;
    glFinish();
    *slot = ms_since(t);
    t = Clock::now();
  };
  // untimed frames count into last_frame directly; timed ones into `times`, copied at the end
  PassTimes& pt = timed ? *times : im.last_frame;
  pt = PassTimes{};
  const double load_ms0 = im.gpu.load_ms();

  // shadow cascades around the camera (each only when its light box moved)
  if (s.shadow_map_size > 0 && s.shadow_cascades > 0) {
    im.render_shadows(view, pt, timed);
    lap(&pt.shadow_ms);
  }

  im.visibility->select(im.scene, view, s, im.list);
  pt.draws = im.list.draws.size();
  pt.instances = im.list.instances.size();
  lap(&pt.cull_ms);
  const glm::mat4 clip_from_world(view.clip_from_world);
  const glm::vec3 sun(glm::normalize(s.sun_direction));
  im.tint.eye = glm::vec3(view.pose.position);
  pt.triangles = im.geometry.run(im.gpu, im.list, im.gbuffer, clip_from_world, sun, s.translucency,
                                  s.normal_maps, im.tint);
  lap(&pt.geometry_ms);
  pt.mesh_load_ms = im.gpu.load_ms() - load_ms0;
  if (im.ssao) {
    im.ssao->run(im.gbuffer, clip_from_world, s, im.empty_vao.get());
    lap(&pt.ssao_ms);
  }

  LightingInputs in;
  in.world_from_clip = glm::mat4(glm::inverse(view.clip_from_world));
  in.cascades = im.cascades;
  in.view_forward = -glm::normalize(glm::vec3(glm::inverse(view.camera_from_world)[2]));
  in.eye = glm::vec3(view.pose.position);
  in.shadow_map = im.shadow.map();
  in.shadow_size = im.shadow.size();
  in.shadow_distance = static_cast<float>(im.cascades.empty() ? 0.0 : im.cascades.back().far);
  in.sky = im.sky.cube();
  in.ao = im.ssao ? im.ssao->result() : 0;
  in.terrain_edge = im.terrain_edge;
  im.lighting.run(im.gbuffer, in, s, im.empty_vao.get());
  lap(&pt.lighting_ms);
  GLuint final_hdr = im.lighting.hdr(), final_fbo = im.lighting.fbo();
  if (im.scatter) {
    // the sun as a point at infinity; no rays when it is behind the camera (clip w <= 0)
    const glm::dvec4 c = view.clip_from_world * glm::dvec4(glm::normalize(s.sun_direction), 0.0);
    if (c.w > 0) {
      const glm::vec2 sun_pixel(static_cast<float>((c.x / c.w * 0.5 + 0.5) * s.width),
                                static_cast<float>((c.y / c.w * 0.5 + 0.5) * s.height));
      im.scatter->run(final_hdr, im.gbuffer, sun_pixel, s, im.empty_vao.get());
      final_hdr = im.scatter->hdr(), final_fbo = im.scatter->fbo();
    }
    lap(&pt.scatter_ms);
  }
  im.tonemap.run(final_hdr, s, im.empty_vao.get());
  lap(&pt.post_ms);

  // read back (GL rows are bottom-up; FrameImage rows are top-down)
  const int w = s.width, h = s.height;
  const size_t n = static_cast<size_t>(w) * h;
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  im.hdr_rows.resize(n * 4);
  glNamedFramebufferReadBuffer(final_fbo, GL_COLOR_ATTACHMENT0);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, final_fbo);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_HALF_FLOAT, im.hdr_rows.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, im.gbuffer.fbo.get());
  im.normal_rows.resize(n * 3);
  glNamedFramebufferReadBuffer(im.gbuffer.fbo.get(), GL_COLOR_ATTACHMENT2);
  glReadPixels(0, 0, w, h, GL_RGB, GL_HALF_FLOAT, im.normal_rows.data());
  im.id_rows.resize(n * 2);
  glNamedFramebufferReadBuffer(im.gbuffer.fbo.get(), GL_COLOR_ATTACHMENT3);
  glReadPixels(0, 0, w, h, GL_RG_INTEGER, GL_UNSIGNED_INT, im.id_rows.data());
  im.depth_rows.resize(n);
  glReadPixels(0, 0, w, h, GL_DEPTH_COMPONENT, GL_FLOAT, im.depth_rows.data());
  im.ldr_rows.resize(n * 3);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, im.tonemap.fbo());
  glNamedFramebufferReadBuffer(im.tonemap.fbo(), GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, im.ldr_rows.data());
  glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
  check_gl("read back");

  out.width = w, out.height = h;
  flip_rows(im.hdr_rows, out.rgba, w, h, 4);
  flip_rows(im.normal_rows, out.normal, w, h, 3);
  flip_rows(im.ldr_rows, out.preview, w, h, 3);
  out.cls.resize(n);
  out.instance.resize(n);
  out.depth.resize(n);
  for (int y = 0; y < h; ++y) {
    const size_t src = static_cast<size_t>(h - 1 - y) * w, dst = static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const uint32_t cls = im.id_rows[(src + x) * 2] & kGBufferClassMask;
      out.cls[dst + x] = cls;
      out.instance[dst + x] = im.id_rows[(src + x) * 2 + 1];
      out.depth[dst + x] = cls == static_cast<uint32_t>(SemanticClass::kSky)
                               ? std::numeric_limits<float>::infinity()
                               : static_cast<float>(view.depth_from_buffer(im.depth_rows[src + x]));
    }
  }
  // Streaming: pages get a quarter of the budget (they are cheap to read again), the GPU
  // copies of meshes what the pages leave.
  im.visibility->end_frame(s.memory_budget_bytes / 4);
  const uint64_t held = im.visibility->resident_bytes();
  im.gpu.end_frame(s.memory_budget_bytes > held ? s.memory_budget_bytes - held : 0);
  if (timed) {
    pt.readback_ms = ms_since(t);
    pt.total_ms = ms_since(start);
    im.last_frame = pt;
  }
}

}  // namespace sylva::render
