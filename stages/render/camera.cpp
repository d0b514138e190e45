#include "stages/render/camera.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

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
constexpr double kDeg = 3.14159265358979323846 / 180.0;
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
  std::vector<KeyframeSpec> keyframes;
  template <class V> void visit(V& v) {
    v.field("fps", fps, "frame rate; 0 = render.camera.fps", params::at_least(0));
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
  // Over the ground when the scene has one: the scene box also holds the crowns of edge
  // trees and the tiles' skirts, and a camera there stands off the terrain looking at sky.
  glm::dvec2 lo(scene.bounds_min.x, scene.bounds_min.z), hi(scene.bounds_max.x, scene.bounds_max.z);
  const Heightfield& g = scene.ground;
  if (g.nx >= 2 && g.nz >= 2) {
    lo = glm::max(lo, glm::dvec2(g.x0, g.z0));
    hi = glm::min(hi, glm::dvec2(g.x0 + (g.nx - 1) * g.dx, g.z0 + (g.nz - 1) * g.dz));
  }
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

}  // namespace sylva::render
