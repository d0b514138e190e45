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
#include <glm/vec3.hpp>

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
// Metres of terrain the view of a camera at `position` (x, z) with `yaw` (deg; 0 = +z,
// 90 = +x) crosses before the square [lo, hi], in its nearest horizontal direction
// (nine directions across the horizontal field of view `hfov_deg`).
double terrain_ahead(glm::dvec2 position, double yaw, double hfov_deg, glm::dvec2 lo, glm::dvec2 hi);

}  // namespace sylva::render
