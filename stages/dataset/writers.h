#pragma once
// sylva-dataset: the dataset writers of a rendered shot (issue 18). They read a shot folder
// render/<shot>/ as sylva-render leaves it (stages/render/frame_output.h: frame.####.exr
// with Z / class / instanceId ground truth, frame.####.png previews, cameras.json) and the
// plant list, and write, inside the same folder, what the field's tools read:
//
//   colmap/sparse/0/{cameras,images,points3D}.{txt,bin}   COLMAP 3.8 model (text + binary)
//   colmap/images/frame.####.png                          the previews (hard links, or copies)
//   transforms.json + depth/depth.####.{png,exr}          nerfstudio
//   masks/semantic.####.png, instance.####.png, instances.json
//   coco.json                                             COCO instances (uncompressed RLE)
//   flow/flow.####.exr                                    forward flow (camera paths only)
//
// Conventions (cameras.json's): world metres, y up; pixel coordinates with the origin at the
// top-left CORNER of the top-left pixel, so pixel (i, j) has its centre at (i + 0.5, j + 0.5)
// (COLMAP's convention, and nerfstudio's: its rays go through index + 0.5); OpenCV camera axes
// for COLMAP (x right, y down, z forward), OpenGL axes for transform_matrix.
//
// Determinism: every output is a function of the shot, the plant list and the recipe's
// `dataset` section; frames are processed in parallel (TBB) into per-frame results that are
// assembled in frame order, so any --threads gives byte-identical files.
//
// COLMAP points3D: up to dataset.points_per_frame per frame, one per cell of a stratified
// grid at a pixel chosen by a hash of (frame, cell), unprojected from the EXR depth, coloured
// from the preview. Its track: its own frame, and every frame within dataset.track_window
// positions of the shot's list (the cost stays bounded for long shots: at most 2 x window
// projections per point) where it projects in front of the camera, inside the frame, and
// that frame's depth agrees within max(depth_tolerance_min, depth_tolerance x depth) both at
// the pixel holding the projection and as the bilinear interpolation of inverse depth over
// the four pixel centres around it (exact on planes; mixed surfaces at occlusion edges and
// sky disagree). The 2D points are those exact projections, so ERROR is 0.
//
// Memory: frames are read in blocks of 8 plus the track window on each side; a processed
// frame keeps only its depth while later frames may look at it; every frame's tree masks
// (COCO RLE) are kept until coco.json and the instance masks are written.
//
// Atomicity: nothing is written before every frame of the list was found complete (missing
// frames: IoError naming them). Each folder (colmap/, depth/, masks/, flow/) is filled under
// a temporary name and swapped in whole (renameat2 RENAME_EXCHANGE, or a rename when there
// was none); transforms.json and coco.json are written atomically after their folders. A
// killed run leaves the previous outputs or none, and at worst a "<folder>.tmp-*" folder.

#include <array>
#include <cstdint>
#include <filesystem>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/dataset_params.h"

namespace sylva::dataset_writers {

// ---- inputs --------------------------------------------------------------------------

// One frame's camera from cameras.json.
struct ShotCamera {
  int frame = 0;
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels, corner origin
  glm::dmat4 world_from_cv{1.0};          // camera-to-world, OpenCV axes
  glm::dmat4 cv_from_world{1.0};          // its inverse (world-to-camera)
  glm::dmat4 world_from_gl{1.0};          // camera-to-world, OpenGL axes (transform_matrix)
  std::string fingerprint;                // the EXR's sylva:fingerprint

  glm::dvec3 centre() const { return glm::dvec3(world_from_cv[3]); }
  // OpenCV camera coordinates of a world point.
  glm::dvec3 to_camera(const glm::dvec3& world) const {
    return glm::dvec3(cv_from_world * glm::dvec4(world, 1.0));
  }
  // World point of pixel coordinates (u, v) (corner origin) at planar depth z.
  glm::dvec3 unproject(double u, double v, double z) const {
    const glm::dvec4 c((u - cx) / fx * z, (v - cy) / fy * z, z, 1.0);
    return glm::dvec3(world_from_cv * c);
  }
};

// The ground truth of one frame (the EXR channels the writers use, and the preview).
struct FrameData {
  int frame = 0;
  int width = 0, height = 0;
  std::vector<float> z;       // planar depth (m), +inf on sky; row-major from the top row
  std::vector<uint32_t> cls;  // SemanticClass
  std::vector<uint32_t> instance;
  std::vector<uint8_t> rgb;  // preview RGB8 (empty when not read)
  size_t at(int x, int y) const { return static_cast<size_t>(y) * width + x; }
};

// cameras.json of a shot, by frame. IoError when unreadable; InputError when malformed.
std::vector<ShotCamera> read_cameras_json(const std::filesystem::path& file);
// Reads Z, class and instanceId of a frame EXR (and the preview PNG when `preview` is not
// empty). IoError when a file cannot be read or lacks a channel.
FrameData read_frame(const std::filesystem::path& exr, const std::filesystem::path& preview,
                     int frame);

// ---- writers' building blocks (public for the tests) -----------------------------------

// Instance ids of trees (the EXR instanceId range [0, 2^30): plant ids of plants.csv).
inline constexpr uint32_t kTreeIdLimit = kPlantIdLimit;
// Distinct trees a shot's 16-bit instance masks can name (value 0 = no tree).
inline constexpr size_t kMaxMaskTrees = 65535;

// One tree seen in one frame: its pixels as COCO uncompressed RLE.
struct TreeMask {
  uint32_t plant_id = 0;
  // Column-major run lengths (x outer, y inner, as COCO/pycocotools), starting with a
  // background run (0 when the first pixel is the tree's), alternating; they sum to w·h.
  std::vector<uint32_t> counts;
  uint64_t area = 0;                     // pixels
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive pixel bounds
};
// The masks of every tree in `instance` (w × h, row-major), ascending plant id.
std::vector<TreeMask> tree_masks(const std::vector<uint32_t>& instance, int width, int height);

// The envelope of a plant for visible_fraction (plants.csv's simulation mask): a trunk
// cylinder of trunk_radius over [base, base + crown_bottom] and a crown cylinder of
// crown_radius over [base + crown_bottom, base + crown_top] (vertical, metres).
struct Envelope {
  glm::dvec3 base{0.0};
  double trunk_radius = 0, crown_radius = 0, crown_bottom = 0, crown_top = 0;
};
// Tolerance of the visible_fraction depth test: the depth ground truth may be nearer than
// the envelope by this much (metres + fraction of the envelope's depth) and still count.
inline constexpr double kVisibleToleranceMetres = 0.1;
inline constexpr double kVisibleToleranceRelative = 0.02;
// Pixels beyond the frame's edges that the envelope's projection is counted over (on each
// side, as a multiple of the frame's width/height), sampled every kOutsideStride pixels.
inline constexpr int kOutsideFrames = 1;
inline constexpr int kOutsideStride = 4;
struct Visibility {
  double envelope_pixels = 0;  // projected envelope area (frame + counted surroundings)
  double visible_pixels = 0;   // in-frame envelope pixels not hidden by nearer objects
  double fraction() const { return envelope_pixels > 0 ? visible_pixels / envelope_pixels : 0; }
};
Visibility visible_fraction(const Envelope& env, uint32_t plant_id, const ShotCamera& cam,
                            const FrameData& frame);

// Forward optical flow from frame a to frame b (static scene): for every pixel of a with a
// finite depth, its world point projected into b, minus its own centre; valid where the
// point is in front of b, inside b's frame, and b's depth at that pixel agrees with the
// point's depth in b within max(tol_min, tol_rel · depth).
struct FlowImage {
  int width = 0, height = 0;
  std::vector<float> u, v;     // pixels
  std::vector<uint8_t> valid;  // 0 / 1
};
FlowImage compute_flow(const FrameData& a, const ShotCamera& ca, const FrameData& b,
                       const ShotCamera& cb, double tol_rel, double tol_min);

// COLMAP's quaternion (qw, qx, qy, qz; qw >= 0) of a rotation matrix (world-to-camera).
std::array<double, 4> quaternion_of(const glm::dmat3& r);

// ---- the stage -------------------------------------------------------------------------

struct RunOptions {
  std::string recipe;             // recipe.lock.yaml (empty: defaults)
  std::string plants;             // ecosystem/plants.csv
  std::string frames;             // frame spec (empty: render.frames)
  std::string out;                // the shot folder render/<shot>
  std::vector<std::string> sets;  // --set overrides
};

struct RunStats {
  int frames = 0;
  size_t points3d = 0, observations = 0, annotations = 0, trees = 0;
  int flow_frames = 0;
  double seconds = 0;
  std::vector<std::string> written;  // shot-relative paths of the outputs
};

// Writes the formats of dataset.formats into opt.out. InputError for bad options or
// recipe values (exit 2), IoError for missing frames or unwritable outputs (exit 3),
// LimitError when a shot's trees exceed kMaxMaskTrees (exit 4).
RunStats run(const RunOptions& opt);

}  // namespace sylva::dataset_writers
