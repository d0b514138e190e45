#pragma once
// The dataset contract of one shot folder (render/<shot>/):
//
//   frame.####.exr   single-part scanline EXR, ZIP, channels
//                      R, G, B, A   half    linear HDR colour (A = 1)
//                      Z            float   planar view-space depth in metres (distance
//                                           along the optical axis, not along the ray);
//                                           +inf on sky pixels
//                      N.X N.Y N.Z  half    world-space unit surface normal (interpolated
//                                           mesh normal, no normal map), facing the camera
//                                           on two-sided surfaces; 0 on sky
//                      class        uint    SemanticClass (classes.json)
//                      instanceId   uint    render_scene.h ranges; 4294967295 on sky
//                    header: worldToCamera, worldToNDC (M44f, Imath row-vector convention
//                    p' = p·M; camera space x right, y up, +z forward as OpenEXR/RenderMan;
//                    NDC = OpenGL after the divide, x, y in [-1, 1] with (-1, -1) at the
//                    bottom-left, z reversed in [0, 1], 1 at near), intrinsics as
//                    sylva:focalLength (V2f fx, fy) and sylva:principalPoint (V2f cx, cy),
//                    pixels (camera.h), sylva:frame (int), sylva:seed,
//                    sylva:recipeHash, sylva:generator, sylva:fingerprint (strings),
//                    sylva:depth, sylva:normals (descriptions).
//   frame.####.png   tone-mapped, gamma-encoded RGB8 preview
//   cameras.json     intrinsics and extrinsics per frame, OpenCV and OpenGL forms, sorted
//                    by frame: every frame of the shot whose EXR is on disk, whichever
//                    process (chunk) rendered it (merge_cameras_json)
//   classes.json     the class legend and instance-id ranges
//   .cameras.json.lock  the (empty) lock file of the cameras.json merges
// File names come from pipeline/dataset/layout.h.
//
// Every file is written atomically. Nothing depends on the wall clock or on the order in
// which chunks finish, so the same frame is byte-identical in any run or chunk.

#include <cstdint>
#include <filesystem>
#include <future>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/hash.h"
#include "stages/render/camera.h"
#include "stages/render/renderer.h"

namespace sylva::render {

struct FrameMeta {
  int frame = 1;
  uint64_t seed = 0;
  std::string recipe_hash;  // hex
  std::string fingerprint;  // hex: what the frame was rendered from
  CameraView view;
};

void write_frame_exr(const std::filesystem::path& file, const FrameImage& image, const FrameMeta& meta);
void write_preview_png(const std::filesystem::path& file, const FrameImage& image);

// Writes each frame's EXR (and preview) while the caller renders the next one. A frame's
// write (EXR and PNG, mostly zlib) is a quarter of a 1 ha high frame on two cores, and the
// render leaves about a seventh of the cores' time idle, which the write fills. One write
// at a time: write() first waits for the previous one and rethrows its error (IoError), so
// a failed write fails the run at the next frame at the latest, with the frames before it
// complete on disk. The written image is swapped with the
// caller's, whose buffers the next frame reuses: a second frame's worth of memory is held.
// With `background` false (stdin mode, whose driver waits for each frame's file before it
// sends the next pose, and --threads 1) write() returns after the files are on disk.
class FrameWriter {
 public:
  explicit FrameWriter(bool background) : background_(background) {}
  ~FrameWriter();  // waits for a write in flight; its error, if any, is the caller's to miss
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  // Takes `image` (leaving the buffers of an earlier frame in it) and writes it to `exr`,
  // and `png` unless empty. Returns the milliseconds spent waiting for the previous write.
  double write(FrameImage& image, const FrameMeta& meta, const std::filesystem::path& exr,
               const std::filesystem::path& png);
  // Waits for the write in flight (rethrowing its error); the milliseconds waited.
  double finish();
  // Milliseconds the last finished write took (for the debug log).
  double last_write_ms() const { return last_write_ms_; }

 private:
  bool background_;
  FrameImage held_;
  std::future<double> pending_;
  double last_write_ms_ = 0;
};

// True when `file` is a complete EXR whose sylva:fingerprint equals `fingerprint`.
bool frame_is_current(const std::filesystem::path& file, const std::string& fingerprint);

// The sylva:fingerprint of a frame EXR's header; "" when the file is missing or unreadable.
std::string frame_fingerprint(const std::filesystem::path& file);

// cameras.json: {"generator": ..., "conventions": ..., "frames": [{frame, file, width,
//   height, fx, fy, cx, cy, K, world_from_camera_opencv, camera_from_world_opencv,
//   world_from_camera_opengl, pose: {position, yaw, pitch, roll, fov}, fingerprint}]} —
//   matrices row-major, nested lists; `fingerprint` is the EXR's sylva:fingerprint, which
//   ties the record to the frame file it describes.
//
// Merges the records of `frames` (just rendered, or found current) into `shot_dir`'s
// cameras.json, under an exclusive flock of the shot's lock file, so that concurrent
// processes (farm chunks, finishing in any order) each add theirs: read, merge by frame
// number, sort, write a temporary, rename. A record already in the file is kept when it is
// not one of `frames`, its EXR is on disk with the record's fingerprint, and, when `shot`
// is given (the frames the recipe declares, with this run's), its frame belongs to the
// shot; every other record is dropped, so a record always describes the EXR beside it and
// frames that left the shot leave the file. The result depends only on which records
// survive, never on the order of the merges: byte-identical to a single run over the same
// frames. IoError when the lock or the file cannot be written.
void merge_cameras_json(const std::filesystem::path& shot_dir, const std::vector<FrameMeta>& frames,
                        const std::optional<std::vector<int>>& shot);

// One frame's entry of cameras.json (also the pose of a stdin-mode JSON line).
std::string camera_json(const FrameMeta& meta);
void write_classes_json(const std::filesystem::path& file);

}  // namespace sylva::render
