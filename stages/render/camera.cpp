#include "stages/render/camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <queue>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/params.h"
#include "pipeline/core/rng.h"
#include "pipeline/core/text.h"
#include "pipeline/core/yaml.h"

namespace sylva::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
}

glm::dvec3 forward_of(const CameraPose& p) {
  double y = p.yaw * kDeg, x = p.pitch * kDeg;
  return {std::sin(y) * std::cos(x), std::sin(x), std::cos(y) * std::cos(x)};
}

CameraView make_view(const CameraPose& pose, int width, int height, double near, double far) {
  CameraView v;
  v.pose = pose;
  v.width = width, v.height = height, v.near = near, v.far = far;
  glm::dvec3 f = forward_of(pose);
  glm::dvec3 right = glm::normalize(glm::cross(f, glm::dvec3(0, 1, 0)));
  glm::dvec3 up = glm::cross(right, f);
  // roll: clockwise image rotation = camera turned counter-clockwise about forward
  double r = pose.roll * kDeg;
  glm::dvec3 right_r = std::cos(r) * right - std::sin(r) * up;
  glm::dvec3 up_r = std::sin(r) * right + std::cos(r) * up;
  glm::dmat4 world_from_cam(1.0);
  world_from_cam[0] = glm::dvec4(right_r, 0);
  world_from_cam[1] = glm::dvec4(up_r, 0);
  world_from_cam[2] = glm::dvec4(-f, 0);
  world_from_cam[3] = glm::dvec4(pose.position, 1);
  v.camera_from_world = glm::inverse(world_from_cam);
  // Reversed-Z perspective into clip depth [0, 1]: d = A/z + B with d(near) = 1, d(far) = 0.
  double t = std::tan(pose.fov * kDeg / 2), aspect = double(width) / height;
  glm::dmat4 P(0.0);
  P[0][0] = 1 / (aspect * t);
  P[1][1] = 1 / t;
  double A = near * far / (far - near), B = -near / (far - near);
  // z_clip = B·z_cam·(-1)... with w_clip = -z_cam: d = z_clip / w_clip = B + A / (-z_cam)
  P[2][2] = -B;
  P[3][2] = A;
  P[2][3] = -1;
  v.clip_from_camera = P;
  v.clip_from_world = P * v.camera_from_world;
  v.fy = (height / 2.0) / t;
  v.fx = v.fy;
  v.cx = width / 2.0, v.cy = height / 2.0;
  return v;
}

glm::dmat4 CameraView::world_from_camera_gl() const { return glm::inverse(camera_from_world); }
glm::dmat4 CameraView::world_from_camera_cv() const {
  glm::dmat4 m = world_from_camera_gl();
  m[1] = -m[1];
  m[2] = -m[2];
  return m;
}

double CameraView::depth_from_buffer(double d) const {
  double A = near * far / (far - near), B = -near / (far - near);
  return A / (d - B);
}

// ---- keyframe files -----------------------------------------------------------------

namespace {
struct KeyframeSpec {
  double time = -1;
  int frame = 0;
  glm::dvec3 position{0};
  std::vector<double> look_at;
  double yaw = 0, pitch = 0, roll = 0, fov = 0;
  template <class V> void visit(V& v) {
    v.field("time", time, "seconds from the first frame", params::at_least(0));
    v.field("frame", frame, "frame number (1-based), instead of time", params::at_least(1));
    v.field("position", position, "camera position [x, y, z] (m)");
    v.field("look_at", look_at, "point looked at [x, y, z]; else yaw/pitch/roll");
    // Bounded so that unwrapping (multiples of 360) stays exact; any heading is within it.
    v.field("yaw", yaw, "degrees; 0 = +z, 90 = +x", params::between(-1e6, 1e6));
    v.field("pitch", pitch, "degrees, up positive", params::between(-89.9, 89.9));
    v.field("roll", roll, "degrees", params::between(-1e6, 1e6));
    v.field("fov", fov, "vertical field of view (deg); 0 = render.fov", params::between(0, 170));
  }
};
struct CameraFileSpec {
  double fps = 0;
  std::string heights = "absolute";
  std::vector<KeyframeSpec> keyframes;
  template <class V> void visit(V& v) {
    v.field("fps", fps, "frame rate; 0 = render.camera.fps", params::at_least(0));
    v.field("heights", heights,
            "position y: absolute (world y) | above_terrain (metres above the ground; mode path)",
            params::one_of({"absolute", "above_terrain"}));
    v.list("keyframes", keyframes, "camera keyframes");
  }
};
}  // namespace

CameraPath read_camera_path(const std::filesystem::path& file, double default_fps,
                            double default_fov) {
  YamlFile yf = load_yaml_file(file);
  params::LocationMap locs;
  CameraFileSpec spec = params::read<CameraFileSpec>(yf.name, yf.root, "", nullptr, &locs);
  CameraPath path;
  path.fps = spec.fps > 0 ? spec.fps : default_fps;
  DiagnosticSink sink;
  if (spec.keyframes.empty()) sink.error(SourceLoc{yf.name, 1, 1}, "'keyframes': at least one keyframe is needed");
  if (spec.heights != "absolute")
    sink.error(locs.count("heights") ? locs.at("heights") : SourceLoc{yf.name, 1, 1},
               "'heights: " + spec.heights + "' is for render.camera.mode path; keyframes of mode file "
               "give world positions (remove it, or render with mode path)");
  for (size_t i = 0; i < spec.keyframes.size(); ++i) {
    const KeyframeSpec& k = spec.keyframes[i];
    std::string key = "keyframes[" + std::to_string(i) + "]";
    auto loc = [&](const std::string& sub) {
      auto it = locs.find(key + "." + sub);
      if (it != locs.end()) return it->second;
      it = locs.find(key + ".position");
      return it != locs.end() ? it->second : SourceLoc{yf.name, 0, 0};
    };
    double t = k.time >= 0 ? k.time : k.frame > 0 ? (k.frame - 1) / path.fps : -1;
    if (t < 0) {
      sink.error(loc("position"), "'" + key + "': give 'time' (seconds) or 'frame'");
      continue;
    }
    if (!path.times.empty() && t <= path.times.back())
      sink.error(loc(k.time >= 0 ? "time" : "frame"), "'" + key + "': keyframe times must increase");
    CameraPose p;
    p.position = k.position;
    p.fov = k.fov > 0 ? k.fov : default_fov;
    p.roll = k.roll;
    if (!k.look_at.empty()) {
      if (k.look_at.size() != 3) {
        sink.error(loc("look_at"), "'" + key + ".look_at': expected [x, y, z]");
        continue;
      }
      glm::dvec3 d = glm::dvec3(k.look_at[0], k.look_at[1], k.look_at[2]) - k.position;
      double len = glm::length(d);
      if (len < 1e-9) {
        sink.error(loc("look_at"), "'" + key + ".look_at': equals the position");
        continue;
      }
      d /= len;
      p.pitch = std::asin(std::clamp(d.y, -1.0, 1.0)) / kDeg;
      if (std::abs(p.pitch) > 89.9) {
        sink.error(loc("look_at"), "'" + key + ".look_at': straight up or down is not supported (|pitch| <= 89.9)");
        continue;
      }
      p.yaw = std::atan2(d.x, d.z) / kDeg;
    } else {
      p.yaw = k.yaw, p.pitch = k.pitch;
    }
    // unwrap yaw so interpolation takes the shorter way
    if (!path.poses.empty()) {
      double prev = path.poses.back().yaw;
      // One step, not a loop of ±360 (a loop ran for ever on a yaw of 1e300 or inf).
      p.yaw = prev + std::remainder(p.yaw - prev, 360.0);
    }
    path.times.push_back(t);
    path.poses.push_back(p);
  }
  sink.throw_if_any();
  return path;
}

CameraPose CameraPath::at_frame(int frame) const {
  SYLVA_CHECK(!poses.empty());
  double t = (frame - 1) / fps;
  if (t <= times.front()) return poses.front();
  if (t >= times.back()) return poses.back();
  size_t i = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  double a = (t - times[i]) / (times[i + 1] - times[i]);
  const CameraPose &p = poses[i], &q = poses[i + 1];
  CameraPose r;
  r.position = p.position + a * (q.position - p.position);
  r.yaw = p.yaw + a * (q.yaw - p.yaw);
  r.pitch = p.pitch + a * (q.pitch - p.pitch);
  r.roll = p.roll + a * (q.roll - p.roll);
  r.fov = p.fov + a * (q.fov - p.fov);
  return r;
}

// ---- random cameras -----------------------------------------------------------------

void terrain_square(const RenderScene& scene, glm::dvec2& lo, glm::dvec2& hi) {
  // Over the ground when the scene has one: the scene box also holds the crowns of edge
  // trees and the tiles' skirts, and a camera there stands off the terrain looking at sky.
  lo = {scene.bounds_min.x, scene.bounds_min.z}, hi = {scene.bounds_max.x, scene.bounds_max.z};
  const Heightfield& g = scene.ground;
  if (g.nx >= 2 && g.nz >= 2) {
    lo = glm::max(lo, glm::dvec2(g.x0, g.z0));
    hi = glm::min(hi, glm::dvec2(g.x0 + (g.nx - 1) * g.dx, g.z0 + (g.nz - 1) * g.dz));
  }
}

double terrain_ahead(glm::dvec2 position, double yaw, double hfov_deg, glm::dvec2 lo, glm::dvec2 hi) {
  double nearest = std::numeric_limits<double>::infinity();
  for (int k = -4; k <= 4; ++k) {
    double a = (yaw + 0.125 * k * hfov_deg) * kDeg;
    glm::dvec2 d(std::sin(a), std::cos(a));  // (x, z)
    double t = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 2; ++axis) {
      if (d[axis] > 1e-12) t = std::min(t, (hi[axis] - position[axis]) / d[axis]);
      if (d[axis] < -1e-12) t = std::min(t, (lo[axis] - position[axis]) / d[axis]);
    }
    nearest = std::min(nearest, std::max(t, 0.0));
  }
  return nearest;
}

CameraPose random_camera(const RenderScene& scene, const RandomCameraSpec& spec, uint64_t seed,
                         int frame) {
  RandomStream rs(seed, {hash64("render.camera.random"), static_cast<uint64_t>(frame)});
  glm::dvec2 lo, hi;
  terrain_square(scene, lo, hi);
  double x0 = lo.x + spec.margin, x1 = hi.x - spec.margin;
  double z0 = lo.y + spec.margin, z1 = hi.y - spec.margin;
  if (x0 > x1) x0 = x1 = 0.5 * (lo.x + hi.x);
  if (z0 > z1) z0 = z1 = 0.5 * (lo.y + hi.y);
  const double hfov =
      2 * std::atan(std::tan(0.5 * spec.fov * kDeg) * std::max(spec.aspect, 1e-6)) / kDeg;
  // At most 0.4 × the terrain's shorter side (0.8 of the distance from its centre to an
  // edge; such views are common there), so that a small terrain keeps varied cameras instead
  // of the few poses near its centre that see the most.
  const double need = std::min(spec.edge_distance, 0.4 * std::min(hi.x - lo.x, hi.y - lo.y));
  std::optional<CameraPose> best;  // the free pose that sees the most terrain so far
  double best_ahead = -1;
  std::vector<Trunk> near;
  for (int attempt = 0; attempt < 256; ++attempt) {
    double x = rs.uniform(x0, x1), z = rs.uniform(z0, z1);
    double h = rs.uniform(spec.height_min, std::max(spec.height_min, spec.height_max));
    double yaw = rs.uniform(0, 360);
    double pitch = rs.uniform(spec.pitch_min, std::max(spec.pitch_min, spec.pitch_max));
    // The view test first: it needs no trunks, and a pose it would not choose need not ask a
    // streamed scene for the trunks around it (the same choice as testing trunks first).
    double ahead = 0;
    if (spec.edge_distance > 0) {
      ahead = terrain_ahead({x, z}, yaw, hfov, lo, hi);
      if (!(ahead >= need || ahead > best_ahead)) continue;
    }
    const std::vector<Trunk>* trunks = &scene.trunks;
    if (scene.trunk_query) {
      near.clear();
      scene.trunk_query->trunks_near(x, z, spec.trunk_clearance, near);
      trunks = &near;
    }
    bool free = true;
    for (const Trunk& t : *trunks) {
      double dx = x - t.base.x, dz = z - t.base.z, r = t.radius + spec.trunk_clearance;
      if (dx * dx + dz * dz < r * r) { free = false; break; }
    }
    if (!free) continue;
    CameraPose p;
    p.position = {x, scene.ground.at(x, z) + h, z};
    p.yaw = yaw, p.pitch = pitch, p.roll = 0, p.fov = spec.fov;
    if (spec.edge_distance <= 0) return p;
    if (ahead >= need) return p;
    if (ahead > best_ahead) best = p, best_ahead = ahead;
  }
  if (best) return *best;
  throw LimitError("no camera position outside the trunks found in 256 tries for frame " +
                   std::to_string(frame) + "; lower render.camera.trunk_clearance or render.camera.margin");
}

// ---- path cameras -------------------------------------------------------------------

double smooth_ground(const Heightfield& g, double x, double z) {
  if (g.nx < 2 || g.nz < 2 || g.heights.size() != static_cast<size_t>(g.nx) * g.nz) return g.at(x, z);
  auto weights = [](double f, double w[4]) {
    const double f2 = f * f, f3 = f2 * f;
    w[0] = (1 - f) * (1 - f) * (1 - f) / 6;
    w[1] = (3 * f3 - 6 * f2 + 4) / 6;
    w[2] = (-3 * f3 + 3 * f2 + 3 * f + 1) / 6;
    w[3] = f3 / 6;
  };
  const double u = std::clamp((x - g.x0) / g.dx, 0.0, g.nx - 1.0);
  const double v = std::clamp((z - g.z0) / g.dz, 0.0, g.nz - 1.0);
  const int i = static_cast<int>(std::floor(u)), k = static_cast<int>(std::floor(v));
  double wu[4], wv[4];
  weights(u - i, wu);
  weights(v - k, wv);
  double h = 0;
  for (int b = 0; b < 4; ++b) {
    const int kk = std::clamp(k - 1 + b, 0, g.nz - 1);
    for (int a = 0; a < 4; ++a) {
      const int ii = std::clamp(i - 1 + a, 0, g.nx - 1);
      h += wu[a] * wv[b] * g.heights[static_cast<size_t>(kk) * g.nx + ii];
    }
  }
  return h;
}

PathKeyframes read_path_keyframes(const std::filesystem::path& file) {
  YamlFile yf = load_yaml_file(file);
  params::LocationMap locs;
  CameraFileSpec spec = params::read<CameraFileSpec>(yf.name, yf.root, "", nullptr, &locs);
  PathKeyframes out;
  out.file = yf.name;
  out.fps = spec.fps;
  out.above_terrain = spec.heights == "above_terrain";
  DiagnosticSink sink;
  SourceLoc list_at{yf.name, 1, 1};
  {
    const YAML::Node& root = yf.root;
    if (root && root.IsMap()) {
      const YAML::Node list = static_cast<const YAML::Node&>(root)["keyframes"];
      if (list) list_at = yaml_loc(yf.name, list);
    }
  }
  if (spec.keyframes.size() < 2)
    sink.error(list_at, "'keyframes': a camera path needs at least two keyframes, found " +
                            std::to_string(spec.keyframes.size()) +
                            "; add the positions it passes through (or use render.camera.mode fixed "
                            "for a single pose)");
  auto finite = [](const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); };
  for (size_t i = 0; i < spec.keyframes.size(); ++i) {
    const KeyframeSpec& k = spec.keyframes[i];
    const std::string key = "keyframes[" + std::to_string(i) + "]";
    auto loc = [&](const std::string& sub) {
      auto it = locs.find(key + "." + sub);
      if (it != locs.end()) return it->second;
      it = locs.find(key + ".position");
      return it != locs.end() ? it->second : list_at;
    };
    if (!locs.count(key + ".position")) {
      sink.error(list_at, "'" + key + "': no 'position' [x, y, z]; every keyframe of a path gives one");
      continue;
    }
    PathKeyframe pk;
    pk.position = k.position;
    pk.at = loc("position");
    pk.fov = k.fov;
    if (!finite(k.position)) {
      sink.error(pk.at, "'" + key + ".position': " + params::Traits<glm::dvec3>::text(k.position) +
                            " is not finite; give numbers (metres)");
      continue;
    }
    if (!out.keys.empty() && glm::length(k.position - out.keys.back().position) < 1e-6) {
      sink.error(pk.at, "'" + key + ".position' repeats the position of keyframes[" + std::to_string(i - 1) +
                            "]; a path moves between keyframes (remove one of them)");
      continue;
    }
    if (!k.look_at.empty()) {
      glm::dvec3 target(0);
      bool ok = k.look_at.size() == 3;
      if (ok) target = {k.look_at[0], k.look_at[1], k.look_at[2]};
      if (!ok || !finite(target)) {
        sink.error(loc("look_at"), "'" + key + ".look_at': expected [x, y, z] of finite numbers");
        continue;
      }
      glm::dvec3 d = target - k.position;
      const double len = glm::length(d);
      if (!(len > 1e-9)) {
        sink.error(loc("look_at"), "'" + key + ".look_at': equals the position");
        continue;
      }
      d /= len;
      pk.has_view = true;
      pk.pitch = std::asin(std::clamp(d.y, -1.0, 1.0)) / kDeg;
      pk.yaw = std::atan2(d.x, d.z) / kDeg;
      if (std::abs(pk.pitch) > 89.9) {
        sink.error(loc("look_at"), "'" + key + ".look_at': straight up or down is not supported (|pitch| <= 89.9)");
        continue;
      }
    } else if (locs.count(key + ".yaw") || locs.count(key + ".pitch")) {
      pk.has_view = true;
      pk.yaw = k.yaw, pk.pitch = k.pitch;
    }
    out.keys.push_back(pk);
  }
  sink.throw_if_any();
  return out;
}

// -- the spline

namespace {
// Barry-Goldman pyramid of the centripetal Catmull-Rom segment between p[1] and p[2].
glm::dvec3 catmull_rom(const glm::dvec3* p, const double* t, double u) {
  const double x = t[1] + u * (t[2] - t[1]);
  auto lerp = [x](const glm::dvec3& a, const glm::dvec3& b, double ta, double tb) {
    return ((tb - x) * a + (x - ta) * b) / (tb - ta);
  };
  const glm::dvec3 a1 = lerp(p[0], p[1], t[0], t[1]), a2 = lerp(p[1], p[2], t[1], t[2]),
                   a3 = lerp(p[2], p[3], t[2], t[3]);
  const glm::dvec3 b1 = lerp(a1, a2, t[0], t[2]), b2 = lerp(a2, a3, t[1], t[3]);
  return lerp(b1, b2, t[1], t[2]);
}
double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}
}  // namespace

SplinePath::SplinePath(const PathKeyframes& keys, const RenderScene& scene, const PathCameraSpec& spec)
    : spec_(spec), above_terrain_(keys.above_terrain), keys_(keys.keys) {
  SYLVA_CHECK(keys_.size() >= 2);
  fps_ = keys.fps > 0 ? keys.fps : spec.fps;
  if (above_terrain_) ground_ = scene.ground;
  const size_t n = keys_.size();
  // control points: phantom ends mirrored, so that the end segments leave straight
  points_.push_back(2.0 * keys_[0].position - keys_[1].position);
  for (const PathKeyframe& k : keys_) points_.push_back(k.position);
  points_.push_back(2.0 * keys_[n - 1].position - keys_[n - 2].position);
  knots_.push_back(0);
  for (size_t i = 1; i < points_.size(); ++i)
    knots_.push_back(knots_.back() + std::sqrt(glm::length(points_[i] - points_[i - 1])));

  // arc-length table: samples about 2 cm apart (at least 32 a segment)
  cumulative_.push_back(0);
  sample_u_.push_back(0);
  glm::dvec3 prev = world(raw(0, 0));
  for (size_t seg = 0; seg + 1 < n; ++seg) {
    const double chord = glm::length(world(keys_[seg + 1].position) - world(keys_[seg].position));
    const int m = std::clamp(static_cast<int>(std::ceil(chord / 0.02)), 32, 1 << 16);
    for (int j = 1; j <= m; ++j) {
      const double u = double(j) / m;
      const glm::dvec3 q = world(raw(seg, u));
      cumulative_.push_back(cumulative_.back() + glm::length(q - prev));
      sample_u_.push_back(static_cast<double>(seg) + u);
      prev = q;
    }
  }

  // views: along the path; a keyframe's own view is an offset from it, blended between keyframes
  auto base_view = [&](double s, double& yaw, double& pitch) {
    const glm::dvec3 p = point_at(s);
    glm::dvec3 d;
    const double L = length(), e = std::min(0.01, 0.5 * L);
    const glm::dvec3 end_tangent = glm::normalize(point_at(L) - point_at(L - e));
    auto ahead = [&](double t) { return t <= L ? point_at(t) : point_at(L) + (t - L) * end_tangent; };
    if (spec_.look_ahead > 0) {
      d = ahead(s + spec_.look_ahead) - p;
    } else {
      d = ahead(s + e) - point_at(std::max(0.0, s - e));
    }
    if (above_terrain_) d.y = 0;
    const double len = glm::length(d);
    if (!(len > 1e-12)) d = end_tangent;
    else d /= len;
    yaw = std::atan2(d.x, d.z) / kDeg;
    pitch = std::asin(std::clamp(d.y, -1.0, 1.0)) / kDeg + spec_.pitch;
  };
  for (size_t k = 0; k < n; ++k) {
    double yaw, pitch;
    base_view(keyframe_distance(k), yaw, pitch);
    yaw_offset_.push_back(keys_[k].has_view ? std::remainder(keys_[k].yaw - yaw, 360.0) : 0.0);
    pitch_offset_.push_back(keys_[k].has_view ? keys_[k].pitch - pitch : 0.0);
    fov_.push_back(keys_[k].fov > 0 ? keys_[k].fov : spec_.fov);
  }

  // every frame and keyframe over the terrain, above the ground, outside every trunk
  glm::dvec2 lo, hi;
  terrain_square(scene, lo, hi);
  lo += spec_.margin, hi -= spec_.margin;
  const bool has_ground = scene.ground.nx >= 2 && scene.ground.nz >= 2;
  std::vector<Trunk> near;
  // a frame: at the keyframe that starts its segment; a keyframe (frame 0): at itself
  auto check = [&](double s, int frame, size_t key) {
    const glm::dvec3 p = point_at(s);
    size_t k = key;
    if (frame > 0) {
      double u;
      locate(s, k, u);
    }
    const std::string where = frame > 0 ? "frame " + std::to_string(frame) : "at the keyframe";
    const std::string between = frame > 0 ? "the path from keyframes[" + std::to_string(k) + "] to keyframes[" +
                                                std::to_string(k + 1) + "] "
                                          : "keyframes[" + std::to_string(k) + "] ";
    const std::string at = "(" + format_double(p.x) + ", " + format_double(p.y) + ", " + format_double(p.z) + ")";
    if (!(p.x >= lo.x && p.x <= hi.x && p.z >= lo.y && p.z <= hi.y))
      throw InputError(keys_[k].at, between + "leaves the terrain at " + at + " (" + where +
                                        "): cameras stay inside x " + format_double(lo.x) + ".." + format_double(hi.x) +
                                        ", z " + format_double(lo.y) + ".." + format_double(hi.y) +
                                        " (the terrain minus render.camera.path.margin " + format_double(spec_.margin) +
                                        " m); move the keyframes inside it or lower the margin");
    if (has_ground && p.y < scene.ground.at(p.x, p.z))
      throw InputError(keys_[k].at, between + "goes under the terrain at " + at + " (" + where + ", ground at y " +
                                        format_double(scene.ground.at(p.x, p.z)) +
                                        "); raise the keyframes or write 'heights: above_terrain'");
    near.clear();
    if (scene.trunk_query) scene.trunk_query->trunks_near(p.x, p.z, 0, near);
    else near = scene.trunks;
    for (const Trunk& t : near) {
      const double dx = p.x - t.base.x, dz = p.z - t.base.z;
      if (dx * dx + dz * dz < double(t.radius) * t.radius && p.y < t.base.y + t.height)
        throw InputError(keys_[k].at, between + "passes through the trunk at (" + format_double(t.base.x) + ", " +
                                          format_double(t.base.z) + ") (radius " + format_double(t.radius) +
                                          " m) at " + at + " (" + where + "); move the keyframes away from it");
    }
  };
  for (size_t k = 0; k < n; ++k) check(keyframe_distance(k), 0, k);
  const int frames = frame_count();
  for (int f = 1; f <= frames; ++f) check((f - 1) * spec_.speed / fps_, f, 0);
  // every frame's pose, yaw unwrapped along the path (continuous, as the walk's)
  for (int f = 1; f <= frames; ++f) {
    CameraPose p = pose_at(f);
    if (!poses_.empty()) p.yaw = poses_.back().yaw + std::remainder(p.yaw - poses_.back().yaw, 360.0);
    poses_.push_back(p);
  }
}

CameraPose SplinePath::at_frame(int frame) const {
  return poses_[static_cast<size_t>(std::clamp(frame, 1, static_cast<int>(poses_.size())) - 1)];
}

glm::dvec3 SplinePath::raw(size_t segment, double u) const {
  return catmull_rom(&points_[segment], &knots_[segment], u);
}

glm::dvec3 SplinePath::world(const glm::dvec3& r) const {
  return above_terrain_ ? glm::dvec3(r.x, smooth_ground(ground_, r.x, r.z) + r.y, r.z) : r;
}

void SplinePath::locate(double s, size_t& segment, double& u) const {
  const size_t segments = keys_.size() - 1;
  s = std::clamp(s, 0.0, length());
  size_t j = static_cast<size_t>(std::upper_bound(cumulative_.begin(), cumulative_.end(), s) - cumulative_.begin());
  j = std::clamp<size_t>(j, 1, cumulative_.size() - 1);
  const double span = cumulative_[j] - cumulative_[j - 1];
  const double f = span > 0 ? (s - cumulative_[j - 1]) / span : 0;
  const double su = sample_u_[j - 1] + f * (sample_u_[j] - sample_u_[j - 1]);
  segment = std::min(static_cast<size_t>(std::floor(su)), segments - 1);
  u = std::clamp(su - static_cast<double>(segment), 0.0, 1.0);
}

glm::dvec3 SplinePath::point_at(double s) const {
  size_t seg;
  double u;
  locate(s, seg, u);
  return world(raw(seg, u));
}

double SplinePath::keyframe_distance(size_t k) const {
  // the table's samples at a segment's start have sample_u_ == k exactly
  const auto it = std::lower_bound(sample_u_.begin(), sample_u_.end(), static_cast<double>(k));
  return cumulative_[static_cast<size_t>(it - sample_u_.begin())];
}

int SplinePath::frame_count() const {
  return static_cast<int>(std::floor(length() * fps_ / spec_.speed + 1e-9)) + 1;
}

CameraPose SplinePath::pose_at(int frame) const {
  const double L = length();
  const double s = std::min(std::max(0, frame - 1) * spec_.speed / fps_, L);
  CameraPose pose;
  pose.position = point_at(s);
  const double e = std::min(0.01, 0.5 * L);
  const glm::dvec3 end_tangent = glm::normalize(point_at(L) - point_at(L - e));
  auto ahead = [&](double t) { return t <= L ? point_at(t) : point_at(L) + (t - L) * end_tangent; };
  glm::dvec3 d = spec_.look_ahead > 0 ? ahead(s + spec_.look_ahead) - pose.position
                                      : ahead(s + e) - point_at(std::max(0.0, s - e));
  if (above_terrain_) d.y = 0;
  const double len = glm::length(d);
  d = len > 1e-12 ? d / len : end_tangent;
  double yaw = std::atan2(d.x, d.z) / kDeg;
  double pitch = std::asin(std::clamp(d.y, -1.0, 1.0)) / kDeg + spec_.pitch;
  // the keyframes' own views and fovs, blended between the two keyframes around s
  size_t k = 0;
  while (k + 2 < keys_.size() && keyframe_distance(k + 1) <= s) ++k;
  const double s0 = keyframe_distance(k), s1 = keyframe_distance(k + 1);
  const double w = smoothstep(s1 > s0 ? (s - s0) / (s1 - s0) : 0);
  yaw += (1 - w) * yaw_offset_[k] + w * yaw_offset_[k + 1];
  pitch += (1 - w) * pitch_offset_[k] + w * pitch_offset_[k + 1];
  pose.yaw = yaw;
  pose.pitch = std::clamp(pitch, -89.9, 89.9);
  pose.roll = 0;
  pose.fov = (1 - w) * fov_[k] + w * fov_[k + 1];
  return pose;
}

// -- the automatic walk

namespace {
constexpr int kStartTries = 256;
constexpr int kGoalTries = 64;
constexpr double kGoalReached = 2;     // m
constexpr double kGoalTimeout = 40;    // s
constexpr double kGoalReach = 60;      // m: farthest goal candidate
constexpr double kRolloutStep = 0.1;   // s
double approach(double from, double to, double step) { return from + std::clamp(to - from, -step, step); }
}  // namespace

PathWalk::PathWalk(const RenderScene& scene, const PathCameraSpec& spec, uint64_t seed)
    : scene_(scene), spec_(spec), seed_(seed) {
  dt_ = 1.0 / spec_.fps;
  glm::dvec2 lo, hi;
  terrain_square(scene, lo, hi);
  lo_ = lo + spec_.margin, hi_ = hi - spec_.margin;
  if (!(lo_.x < hi_.x && lo_.y < hi_.y))
    throw LimitError("render.camera.path.margin (" + format_double(spec_.margin) + " m) leaves no terrain for the "
                     "path camera on a terrain of " + format_double(hi.x - lo.x) + " x " +
                     format_double(hi.y - lo.y) + " m; lower the margin");
  RandomStream rs(seed_, {hash64("render.camera.path.start")});
  State start;
  bool found = false;
  for (int attempt = 0; attempt < kStartTries && !found; ++attempt) {
    start.p = {rs.uniform(lo_.x, hi_.x), rs.uniform(lo_.y, hi_.y)};
    obstacles_around(start.p, spec_.clearance + 1);
    found = free(start.p);
    // a little room around the start: the walk sets off at rest and must turn to go
    for (const Trunk& t : near_) {
      const double r = t.radius + spec_.clearance + 0.3;
      if (glm::length(start.p - glm::dvec2(t.base.x, t.base.z)) < r) found = false;
    }
  }
  if (!found)
    throw LimitError("the path camera found no free start in " + std::to_string(kStartTries) +
                     " tries (its limit): every one was within render.camera.path.clearance (" +
                     format_double(spec_.clearance) + " m) + 0.3 m of a trunk or rock; lower "
                     "render.camera.path.clearance or render.camera.path.margin");
  states_.push_back(start);
  next_goal();
  // set off down the navigation function
  const double e = 0.3;
  const glm::dvec2 grad((nav_.at(start.p + glm::dvec2(e, 0)) - nav_.at(start.p - glm::dvec2(e, 0))),
                        (nav_.at(start.p + glm::dvec2(0, e)) - nav_.at(start.p - glm::dvec2(0, e))));
  const glm::dvec2 d = glm::length(grad) > 1e-9 ? -grad : goal_ - start.p;
  states_.back().heading = std::atan2(d.x, d.y);
  view_yaw_.push_back(states_.back().heading / kDeg);
}

void PathWalk::next_goal() {
  // a goal some way off (so that the walk goes somewhere), free, and reachable
  const glm::dvec2 from = states_.back().p;
  const double want = std::min(15.0, 0.35 * std::min(hi_.x - lo_.x, hi_.y - lo_.y));
  RandomStream rs(seed_, {hash64("render.camera.path.goal"), static_cast<uint64_t>(goal_index_)});
  // Candidates lie want..kGoalReach from here, not anywhere on the terrain: on a 10 km region a
  // far goal would make the obstacle queries and the navigation field below span kilometres
  // (every scene page read for one step). Ones outside the walk's square are drawn again (a
  // goal clamped onto its edge is one the walk, kept inside, may never reach); the last try
  // is pulled inside.
  auto candidate = [&](bool last) {
    const double a = rs.uniform(0, 2 * kPi), r = rs.uniform(want, kGoalReach);
    const glm::dvec2 c = from + r * glm::dvec2(std::sin(a), std::cos(a));
    const bool inside = c.x >= lo_.x && c.x <= hi_.x && c.y >= lo_.y && c.y <= hi_.y;
    if (inside || !last) return std::pair{c, inside};
    return std::pair{glm::mix(glm::clamp(c, lo_, hi_), 0.5 * (lo_ + hi_), 0.1), true};
  };
  glm::dvec2 g{0};
  std::vector<Trunk> around;
  bool have = false;
  for (int attempt = 0; attempt < kGoalTries; ++attempt) {
    const auto [c, inside] = candidate(attempt + 1 == kGoalTries);
    if (!inside) continue;
    around.clear();
    const double r = spec_.clearance + 0.5;
    if (scene_.trunk_query) {
      scene_.trunk_query->trunks_near(c.x, c.y, r, around);
      scene_.trunk_query->rocks_near(c.x, c.y, r, around);
    } else {
      around = scene_.trunks;
      around.insert(around.end(), scene_.rocks.begin(), scene_.rocks.end());
    }
    bool ok = true;
    for (const Trunk& t : around) ok = ok && glm::length(c - glm::dvec2(t.base.x, t.base.z)) >= t.radius + r;
    if (!ok) continue;
    NavField f = nav_field(from, c);
    if (!have || f.reachable) g = c, nav_ = std::move(f), have = true;
    if (nav_.reachable) break;
  }
  if (!have) g = candidate(true).first, nav_ = nav_field(from, g);
  goal_ = g;
  goal_steps_ = 0;
}

PathWalk::NavField PathWalk::nav_field(glm::dvec2 from, glm::dvec2 goal) const {
  NavField f;
  glm::dvec2 lo = glm::max(glm::min(from, goal) - 8.0, lo_), hi = glm::min(glm::max(from, goal) + 8.0, hi_);
  f.h = 0.2;
  while ((hi.x - lo.x) * (hi.y - lo.y) / (f.h * f.h) > 250000) f.h *= 1.5;
  f.origin = lo;
  f.nx = std::max(2, static_cast<int>(std::ceil((hi.x - lo.x) / f.h)) + 1);
  f.nz = std::max(2, static_cast<int>(std::ceil((hi.y - lo.y) / f.h)) + 1);
  const size_t cells = static_cast<size_t>(f.nx) * f.nz;
  // blocked: cell centres within an obstacle's radius + clearance + 0.2 m
  std::vector<uint8_t> blocked(cells, 0);
  std::vector<Trunk> obstacles;
  const glm::dvec2 centre = 0.5 * (lo + hi);
  const double reach = 0.5 * glm::length(hi - lo) + spec_.clearance + 1;
  if (scene_.trunk_query) {
    scene_.trunk_query->trunks_near(centre.x, centre.y, reach, obstacles);
    scene_.trunk_query->rocks_near(centre.x, centre.y, reach, obstacles);
  } else {
    for (const auto* list : {&scene_.trunks, &scene_.rocks})
      for (const Trunk& t : *list)
        if (glm::length(centre - glm::dvec2(t.base.x, t.base.z)) < reach + t.radius) obstacles.push_back(t);
  }
  for (const Trunk& t : obstacles) {
    const double r = t.radius + spec_.clearance + 0.2;
    const int i0 = std::max(0, static_cast<int>(std::floor((t.base.x - r - lo.x) / f.h)));
    const int i1 = std::min(f.nx - 1, static_cast<int>(std::ceil((t.base.x + r - lo.x) / f.h)));
    const int k0 = std::max(0, static_cast<int>(std::floor((t.base.z - r - lo.y) / f.h)));
    const int k1 = std::min(f.nz - 1, static_cast<int>(std::ceil((t.base.z + r - lo.y) / f.h)));
    for (int k = k0; k <= k1; ++k)
      for (int i = i0; i <= i1; ++i) {
        const double dx = lo.x + i * f.h - t.base.x, dz = lo.y + k * f.h - t.base.z;
        if (dx * dx + dz * dz < r * r) blocked[static_cast<size_t>(k) * f.nx + i] = 1;
      }
  }
  auto cell_of = [&](glm::dvec2 p) {
    const int i = std::clamp(static_cast<int>(std::lround((p.x - lo.x) / f.h)), 0, f.nx - 1);
    const int k = std::clamp(static_cast<int>(std::lround((p.y - lo.y) / f.h)), 0, f.nz - 1);
    return static_cast<size_t>(k) * f.nx + i;
  };
  // Dijkstra from the goal over free cells, then on through blocked ones at 20x the cost
  const double inf = std::numeric_limits<double>::infinity();
  f.d.assign(cells, inf);
  using Item = std::pair<double, size_t>;
  auto run = [&](std::vector<Item> seeds, bool through_blocked) {
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q(std::greater<Item>{}, std::move(seeds));
    while (!q.empty()) {
      auto [d, c] = q.top();
      q.pop();
      if (d > f.d[c]) continue;
      const int i = static_cast<int>(c % f.nx), k = static_cast<int>(c / f.nx);
      for (int dk = -1; dk <= 1; ++dk)
        for (int di = -1; di <= 1; ++di) {
          if (!di && !dk) continue;
          const int ii = i + di, kk = k + dk;
          if (ii < 0 || kk < 0 || ii >= f.nx || kk >= f.nz) continue;
          const size_t n = static_cast<size_t>(kk) * f.nx + ii;
          if (blocked[n] && !through_blocked) continue;
          const double step = f.h * (di && dk ? std::sqrt(2.0) : 1.0) * (blocked[n] ? 20 : 1);
          if (d + step < f.d[n]) f.d[n] = d + step, q.push({f.d[n], n});
        }
    }
  };
  const size_t g = cell_of(goal);
  f.d[g] = 0;
  run({{0.0, g}}, false);
  // reachable: some free cell within 0.6 m of the walk's position has a distance
  {
    const int r = static_cast<int>(std::ceil(0.6 / f.h));
    const size_t c = cell_of(from);
    const int ci = static_cast<int>(c % f.nx), ck = static_cast<int>(c / f.nx);
    for (int k = std::max(0, ck - r); k <= std::min(f.nz - 1, ck + r) && !f.reachable; ++k)
      for (int i = std::max(0, ci - r); i <= std::min(f.nx - 1, ci + r); ++i)
        if (std::isfinite(f.d[static_cast<size_t>(k) * f.nx + i])) f.reachable = true;
  }
  std::vector<Item> seeds;
  for (size_t c = 0; c < cells; ++c)
    if (std::isfinite(f.d[c])) seeds.push_back({f.d[c], c});
  run(std::move(seeds), true);
  for (double& d : f.d)
    if (!std::isfinite(d)) d = 1e6;  // walled in
  return f;
}

double PathWalk::NavField::at(glm::dvec2 p) const {
  // bilinear inside the window; beyond it, the edge's value plus the distance to it
  const glm::dvec2 hi = origin + glm::dvec2((nx - 1) * h, (nz - 1) * h);
  const glm::dvec2 q = glm::clamp(p, origin, hi);
  const double outside = glm::length(p - q);
  const double u = (q.x - origin.x) / h, v = (q.y - origin.y) / h;
  const int i = std::min(static_cast<int>(u), nx - 2), k = std::min(static_cast<int>(v), nz - 2);
  const double fu = u - i, fv = v - k;
  auto D = [&](int a, int b) { return d[static_cast<size_t>(b) * nx + a]; };
  return (1 - fv) * ((1 - fu) * D(i, k) + fu * D(i + 1, k)) + fv * ((1 - fu) * D(i, k + 1) + fu * D(i + 1, k + 1)) +
         outside;
}

void PathWalk::obstacles_around(glm::dvec2 p, double radius) {
  near_.clear();
  if (scene_.trunk_query) {
    scene_.trunk_query->trunks_near(p.x, p.y, radius, near_);
    scene_.trunk_query->rocks_near(p.x, p.y, radius, near_);
    return;
  }
  for (const auto* list : {&scene_.trunks, &scene_.rocks})
    for (const Trunk& t : *list)
      if (glm::length(p - glm::dvec2(t.base.x, t.base.z)) < radius + t.radius) near_.push_back(t);
}

bool PathWalk::free(glm::dvec2 p) const {
  if (!(p.x >= lo_.x && p.x <= hi_.x && p.y >= lo_.y && p.y <= hi_.y)) return false;
  for (const Trunk& t : near_) {
    const double dx = p.x - t.base.x, dz = p.y - t.base.z, r = t.radius + spec_.clearance;
    if (dx * dx + dz * dz < r * r) return false;
  }
  return true;
}

PathWalk::State PathWalk::step(const State& s, double v, double omega) const {
  State n;
  n.v = v, n.omega = omega;
  const double mid = s.heading + 0.5 * omega * dt_;
  n.p = s.p + v * dt_ * glm::dvec2(std::sin(mid), std::cos(mid));
  n.heading = s.heading + omega * dt_;
  return n;
}

// The step is taken only if from where it leads the camera can brake to a stop, holding its
// yaw rate, without entering an obstacle: then braking stays possible at the next frame.
bool PathWalk::admissible(const State& s, double v, double omega) const {
  State t = step(s, v, omega);
  if (!free(t.p)) return false;
  const double brake = spec_.acceleration * dt_;
  for (int guard = 0; t.v > 0 && guard < 1 << 20; ++guard) {
    t = step(t, std::max(0.0, t.v - brake), t.omega);
    if (!free(t.p)) return false;
  }
  return true;
}

void PathWalk::extend(int frame) {
  const double vmax = spec_.speed, wmax = spec_.turn_rate * kDeg;
  const double a = spec_.acceleration, alpha = spec_.turn_acceleration * kDeg;
  const double reach = vmax * std::max(spec_.horizon, vmax / (2 * a) + 2 * dt_) + spec_.clearance + 0.5;
  const int rollout_steps = std::max(1, static_cast<int>(std::ceil(spec_.horizon / kRolloutStep)));
  const double rdt = spec_.horizon / rollout_steps;
  const double keep = spec_.smoothing > 0 ? std::exp(-dt_ / spec_.smoothing) : 0;
  while (static_cast<int>(states_.size()) < frame) {
    const State s = states_.back();
    obstacles_around(s.p, reach);
    // -- plan: the best (speed, yaw rate) target over the horizon
    const double to_goal0 = nav_.at(s.p);
    double best = -1e300, want_v = 0, want_w = 0;
    for (int iv = 0; iv <= 4; ++iv)
      for (int iw = -4; iw <= 4; ++iw) {
        const double vt = vmax * iv / 4.0, wt = wmax * iw / 4.0;
        State r = s;
        double clear = 2, hit = -1;
        for (int k = 1; k <= rollout_steps; ++k) {
          State q;
          q.v = approach(r.v, vt, a * rdt), q.omega = approach(r.omega, wt, alpha * rdt);
          const double mid = r.heading + 0.5 * q.omega * rdt;
          q.p = r.p + q.v * rdt * glm::dvec2(std::sin(mid), std::cos(mid));
          q.heading = r.heading + q.omega * rdt;
          r = q;
          double c = std::min({r.p.x - lo_.x, hi_.x - r.p.x, r.p.y - lo_.y, hi_.y - r.p.y});
          for (const Trunk& t : near_)
            c = std::min(c, glm::length(r.p - glm::dvec2(t.base.x, t.base.z)) - t.radius - spec_.clearance);
          clear = std::min(clear, c);
          if (c < 0) {
            hit = k * rdt;
            break;
          }
        }
        const double progress = (to_goal0 - nav_.at(r.p)) / (vmax * spec_.horizon);
        // the way on from the trajectory's end: down the navigation function
        const double e = 0.3;
        glm::dvec2 g(nav_.at(r.p - glm::dvec2(e, 0)) - nav_.at(r.p + glm::dvec2(e, 0)),
                     nav_.at(r.p - glm::dvec2(0, e)) - nav_.at(r.p + glm::dvec2(0, e)));
        if (!(glm::length(g) > 1e-9)) g = goal_ - r.p;
        const double heading_error = std::abs(std::remainder(std::atan2(g.x, g.y) - r.heading, 2 * kPi)) / kPi;
        double score = progress + 0.5 * (1 - heading_error) + 0.3 * std::clamp(clear, 0.0, 1.0) -
                       0.05 * std::abs(wt) / std::max(wmax, 1e-9);
        if (hit >= 0) score -= 0.5 + 1.5 * (1 - hit / spec_.horizon);
        if (score > best) best = score, want_v = vt, want_w = wt;
      }
    // -- act: one frame towards the target, or the nearest step from which braking is safe
    const double dv = a * dt_, dw = alpha * dt_;
    const double v1 = std::clamp(approach(s.v, want_v, dv), 0.0, vmax);
    const double w1 = std::clamp(approach(s.omega, want_w, dw), -wmax, wmax);
    State next;
    if (admissible(s, v1, w1)) {
      next = step(s, v1, w1);
    } else {
      std::vector<std::pair<double, std::pair<double, double>>> options;
      for (int i = -1; i <= 1; ++i)
        for (int j = -2; j <= 2; ++j) {
          const double v = std::clamp(s.v + i * dv, 0.0, vmax), w = std::clamp(s.omega + 0.5 * j * dw, -wmax, wmax);
          const double cost = std::pow((v - v1) / dv, 2) + std::pow((w - w1) / dw, 2);
          options.push_back({cost, {v, w}});
        }
      std::stable_sort(options.begin(), options.end(),
                       [](const auto& x, const auto& y) { return x.first < y.first; });
      // braking holding the yaw rate is admissible by induction: the last resort
      options.push_back({0, {std::max(0.0, s.v - dv), s.omega}});
      bool moved = false;
      for (const auto& o : options)
        if (admissible(s, o.second.first, o.second.second)) {
          next = step(s, o.second.first, o.second.second);
          moved = true;
          break;
        }
      if (!moved) next = s, next.v = 0, next.omega = 0;  // unreachable: stand still
    }
    states_.push_back(next);
    view_yaw_.push_back(view_yaw_.back() + (next.heading / kDeg - view_yaw_.back()) * (1 - keep));
    // -- the next goal when this one is reached or taking too long
    ++goal_steps_;
    if (glm::length(goal_ - next.p) < kGoalReached || goal_steps_ * dt_ > kGoalTimeout) {
      ++goal_index_;
      next_goal();
    }
  }
}

CameraPose PathWalk::at_frame(int frame) {
  SYLVA_CHECK(frame >= 1);
  extend(frame);
  const State& s = states_[static_cast<size_t>(frame - 1)];
  CameraPose pose;
  pose.position = {s.p.x, smooth_ground(scene_.ground, s.p.x, s.p.y) + spec_.height, s.p.y};
  pose.yaw = view_yaw_[static_cast<size_t>(frame - 1)];
  pose.pitch = spec_.pitch;
  pose.roll = 0;
  pose.fov = spec_.fov;
  return pose;
}

double PathWalk::speed_at(int frame) {
  extend(frame);
  return states_[static_cast<size_t>(frame - 1)].v;
}

double PathWalk::turn_rate_at(int frame) {
  extend(frame);
  return states_[static_cast<size_t>(frame - 1)].omega / kDeg;
}
}  // namespace sylva::render
