#pragma once
// Cameras: poses, the view/projection matrices and intrinsics of a frame, keyframe files,
// seeded random cameras inside the forest. (Frame lists: pipeline/core/frames.h.)
//
// Conventions (also in the dataset README):
//   world: metres, right-handed, y up.
//   pose: position + yaw/pitch/roll in degrees. yaw 0 looks along +z, yaw 90 along +x;
//         pitch > 0 looks up; roll turns the image clockwise about the view direction.
//   OpenGL camera axes: +x right, +y up, -z forward (NeRF/Blender camera-to-world).
//   OpenCV camera axes: +x right, +y down, +z forward.
//   intrinsics: fx = fy = (H/2)/tan(fov/2), cx = W/2, cy = H/2, in pixels with the origin
//   at the top-left corner of the top-left pixel (pixel centres at +0.5; for OpenCV's
//   centre-of-pixel convention use cx - 0.5, cy - 0.5).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/rng.h"
#include "stages/render/render_scene.h"

namespace sylva::render {

struct CameraPose {
  glm::dvec3 position{0, 3.3, 0};
  double yaw = 0, pitch = 0, roll = 0;  // degrees
  double fov = 45;                      // vertical, degrees
};

// Unit vectors of a pose in world space.
glm::dvec3 forward_of(const CameraPose& p);

struct CameraView {
  CameraPose pose;
  int width = 0, height = 0;
  double near = 0.1, far = 300;
  glm::dmat4 camera_from_world;  // OpenGL camera axes
  glm::dmat4 clip_from_camera;   // reversed-Z: depth 1 at near, 0 at far (glClipControl 0..1)
  glm::dmat4 clip_from_world;
  double fx = 0, fy = 0, cx = 0, cy = 0;

  glm::dmat4 world_from_camera_gl() const;  // camera-to-world, OpenGL axes
  glm::dmat4 world_from_camera_cv() const;  // camera-to-world, OpenCV axes
  // Planar view-space depth (metres along the optical axis) of a reversed-Z depth value.
  double depth_from_buffer(double d) const;
};

CameraView make_view(const CameraPose& pose, int width, int height, double near, double far);

// ---- keyframe files -----------------------------------------------------------------
//   fps: 30                      # optional; default render.camera.fps
//   keyframes:                   # at least one, strictly increasing times
//     - time: 0                  # seconds (or `frame: 1`, 1-based, at fps)
//       position: [0, 2, -10]
//       look_at: [0, 2, 0]       # or yaw/pitch/roll in degrees
//       fov: 45                  # optional; default render.fov
// Frame n (1-based) is at time (n - 1)/fps; position, angles and fov are interpolated
// linearly between keyframes (yaw along the shorter way) and held beyond the ends.
struct CameraPath {
  double fps = 30;
  std::vector<double> times;
  std::vector<CameraPose> poses;
  CameraPose at_frame(int frame) const;
};
// Throws InputError with file:line:col for a malformed file, IoError when unreadable.
CameraPath read_camera_path(const std::filesystem::path& file, double default_fps,
                            double default_fov);

// ---- random cameras -----------------------------------------------------------------
struct RandomCameraSpec {
  double height_min = 0.15, height_max = 0.85;
  double pitch_min = -30, pitch_max = 30;
  double margin = 5, trunk_clearance = 0.5;
  double fov = 45;            // vertical (deg)
  double edge_distance = 0;   // ground across the view kept inside the terrain this far (m)
  double aspect = 16.0 / 9.0; // width / height, for the horizontal field of view
};
// A pose inside the scene box (shrunk by margin), at height above the ground, outside
// every trunk (+ clearance), and looking so that every horizontal direction of the view
// crosses at least `edge_distance` metres of terrain before its edge (at most 0.4 × the
// terrain's shorter side; beyond the edge there is only the apron); when no try reaches
// that, the free pose that sees the most terrain. Depends only on (seed, frame): any chunk gives the same
// cameras. Throws LimitError when no free spot is found in 256 tries.
CameraPose random_camera(const RenderScene& scene, const RandomCameraSpec& spec, uint64_t seed,
                         int frame);
// ---- path cameras (render.camera.mode path) ----------------------------------------
// A smooth camera path through the forest at a constant speed, sampled at the frame rate:
// a spline through the keyframes of a file (render.camera.file), or, without a file, an
// automatic walk that never comes within `clearance` of a trunk or a rock.
struct PathCameraSpec {
  double fps = 30;                // frames per second (render.camera.fps; the file's fps wins)
  double fov = 45;                // vertical (deg)
  double speed = 1.2;             // m/s along the path
  double height = 1.6;            // walk: metres above the terrain
  double pitch = 0;               // deg added to the view's pitch (walk: the pitch)
  double clearance = 0.5;         // walk: metres kept from every trunk's radius and rock's reach
  double margin = 5;              // metres kept from the terrain's edge
  double look_ahead = 2;          // file: the view looks at the path this far ahead (m); 0 = tangent
  double smoothing = 0.5;         // walk: time constant of the view's yaw behind the heading (s)
  double turn_rate = 45;          // walk: largest yaw rate (deg/s)
  double turn_acceleration = 90;  // walk: largest change of the yaw rate (deg/s²)
  double acceleration = 0.6;      // walk: largest change of speed (m/s²)
  double horizon = 3;             // walk: how far ahead it plans (s)
};

// The terrain square in (x, z) that cameras stay over: the scene box ∩ the ground grid.
void terrain_square(const RenderScene& scene, glm::dvec2& lo, glm::dvec2& hi);
// Terrain height under (x, z) smoothed by a uniform cubic B-spline of the ground grid (C2; a
// few cm from the bilinear grid): path cameras ride it without jerks at the grid's cells.
double smooth_ground(const Heightfield& ground, double x, double z);

// The keyframes of a path file: the keyframe format above, where `time`/`frame` are not
// needed (the path's speed sets the timing; given ones are ignored) and
//   heights: above_terrain       # optional: position y is metres above the terrain
//                                # (default absolute: world y)
// A keyframe's look_at or yaw/pitch, when given, is the view at that keyframe (else the view
// looks along the path); views and fov blend smoothly (smoothstep in arc length) between
// keyframes. InputError with file:line:col for fewer than two keyframes, a NaN or infinite
// value, two consecutive keyframes at one position, or a malformed file; IoError when
// unreadable.
struct PathKeyframe {
  glm::dvec3 position{0};
  bool has_view = false;
  double yaw = 0, pitch = 0;  // deg, when has_view
  double fov = 0;             // 0 = render.fov
  SourceLoc at;               // the keyframe's position in the file
};
struct PathKeyframes {
  std::string file;
  double fps = 0;             // 0 = render.camera.fps
  bool above_terrain = false;
  std::vector<PathKeyframe> keys;
};
PathKeyframes read_path_keyframes(const std::filesystem::path& file);

// A centripetal Catmull-Rom spline through the keyframes (Yuksel, Schaefer & Keyser 2011:
// C1, through every keyframe, no cusps or self-intersections within a segment), with
// phantom end points mirrored, re-parameterised by arc length: frame n (1-based) is at
// s = (n - 1)·speed/fps metres, and frames past the end hold its last pose.
// The path is checked at every frame and keyframe: a point outside the terrain square
// shrunk by `margin`, under the terrain, or inside a trunk (its radius; no clearance: a file
// may pass close) is an InputError at the keyframe that starts its segment, naming the frame,
// the point and the fix.
class SplinePath {
 public:
  SplinePath(const PathKeyframes& keys, const RenderScene& scene, const PathCameraSpec& spec);
  // Frame n's pose (yaw unwrapped from frame 1 on: continuous, not wrapped to ±180°).
  CameraPose at_frame(int frame) const;
  double length() const { return cumulative_.empty() ? 0 : cumulative_.back(); }
  int frame_count() const;                 // frames until the end of the path
  double keyframe_distance(size_t k) const;  // arc length at keyframe k
  glm::dvec3 point_at(double s) const;     // world position at arc length s (clamped)

 private:
  glm::dvec3 raw(size_t segment, double u) const;  // spline (x, y or height, z), u in [0, 1]
  glm::dvec3 world(const glm::dvec3& raw) const;
  CameraPose pose_at(int frame) const;  // yaw in (-180, 180]
  void locate(double s, size_t& segment, double& u) const;
  PathCameraSpec spec_;
  Heightfield ground_;                     // above_terrain paths: the heights under them
  bool above_terrain_ = false;
  std::vector<glm::dvec3> points_;         // keyframe positions (y: height when above_terrain)
  std::vector<double> knots_;              // centripetal knots incl. the phantom ends
  std::vector<PathKeyframe> keys_;
  std::vector<double> yaw_offset_, pitch_offset_, fov_;  // per keyframe
  std::vector<double> cumulative_;         // arc length at every table sample
  std::vector<double> sample_u_;           // (segment + u) of every table sample
  double fps_ = 30;
  std::vector<CameraPose> poses_;          // every frame until the end
};

// The automatic walk: from a seeded free start it heads for seeded free goals in turn, each
// 15 m or more away where the terrain allows and reachable around the obstacles (the next one
// within 2 m of the last, or after 40 s), choosing its speed (0..speed) and yaw rate
// (|.| <= turn_rate) by a dynamic window (Fox, Burgard & Thrun 1997): trajectories of
// `horizon` seconds are scored by progress along a grid navigation function to the goal
// (distance around the obstacles, so that dead ends do not trap it), heading, clearance and straightness,
// and a step is taken only if the camera can still brake to a stop (at `acceleration`,
// holding its yaw rate) outside every trunk radius + clearance, rock reach + clearance and
// the terrain square minus margin, so no frame is ever inside one (braking is always
// possible, by induction; a stopped camera may turn on the spot). Speed and yaw rate change
// by at most acceleration/fps and turn_acceleration/fps per frame; the view's yaw follows the
// heading with time constant `smoothing`. Heights: `height` above smooth_ground().
// Frame n depends only on (scene, spec, seed, n): a chunk recomputes the walk from frame 1.
// Throws LimitError when no free start is found in 256 tries or the margin leaves no terrain.
class PathWalk {
 public:
  PathWalk(const RenderScene& scene, const PathCameraSpec& spec, uint64_t seed);
  CameraPose at_frame(int frame);  // extends the walk as far as needed
  // Internal state of a frame, for tests: speed (m/s) and yaw rate (deg/s) of the step into it.
  double speed_at(int frame);
  double turn_rate_at(int frame);

  struct State {
    glm::dvec2 p{0};
    double heading = 0;  // rad; 0 = +z, pi/2 = +x
    double v = 0;        // m/s
    double omega = 0;    // rad/s
  };

 private:
  void extend(int frame);
  void obstacles_around(glm::dvec2 p, double radius);
  bool free(glm::dvec2 p) const;
  bool admissible(const State& s, double v, double omega) const;
  State step(const State& s, double v, double omega) const;
  void next_goal();
  // Distance to the goal around the obstacles (Dijkstra on a grid of the window around the
  // walk and its goal; through obstacles at 20x the cost): the walk's guide out of dead ends.
  struct NavField {
    glm::dvec2 origin{0};
    double h = 0.2;
    int nx = 0, nz = 0;
    std::vector<double> d;
    bool reachable = false;  // the walk's cell reaches the goal around the obstacles
    double at(glm::dvec2 p) const;
  };
  NavField nav_field(glm::dvec2 from, glm::dvec2 goal) const;

  const RenderScene& scene_;
  PathCameraSpec spec_;
  uint64_t seed_;
  glm::dvec2 lo_{0}, hi_{0};  // the terrain square minus the margin
  double dt_ = 1.0 / 30;
  std::vector<Trunk> near_;   // obstacles around the current position
  std::vector<State> states_;
  std::vector<double> view_yaw_;  // deg
  glm::dvec2 goal_{0};
  NavField nav_;
  int goal_index_ = 0, goal_steps_ = 0;
};

// Metres of terrain the view of a camera at `position` (x, z) with `yaw` (deg; 0 = +z,
// 90 = +x) crosses before the square [lo, hi], in its nearest horizontal direction
// (nine directions across the horizontal field of view `hfov_deg`).
double terrain_ahead(glm::dvec2 position, double yaw, double hfov_deg, glm::dvec2 lo, glm::dvec2 hi);

}  // namespace sylva::render
