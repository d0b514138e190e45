// Fuzzes the camera keyframe-file reader (stages/render/camera.h read_camera_path) and the
// interpolation of an accepted path (at_frame, make_view over the first frames). Any input
// ends in a path, an InputError or an IoError, within the -timeout.
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "stages/render/camera.h"
#include "tests/fuzz/fuzz_support.h"

// random_camera() in camera.cpp samples the render scene's terrain, which is defined with
// the renderer (render_scene.cpp, needing its GL materials); read_camera_path never calls it.
double sylva::render::Heightfield::at(double, double) const {
  sylva::fuzz::finding("Heightfield::at called from read_camera_path");
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path file = sylva::fuzz::scratch_dir() / "cameras.yaml";
  sylva::fuzz::write_bytes(file, std::string_view(reinterpret_cast<const char*>(data), size));
  try {
    sylva::render::CameraPath path = sylva::render::read_camera_path(file, 30, 45);
    for (int frame = 1; frame <= 8; ++frame) {
      sylva::render::CameraPose p = path.at_frame(frame);
      (void)sylva::render::make_view(p, 16, 9, 0.1, 300);
    }
  } catch (const sylva::InputError&) {
  } catch (const sylva::IoError&) {
  }
  return 0;
}
