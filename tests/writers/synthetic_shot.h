#pragma once
// An analytic shot for the writers' tests: a ground plane (y = 0) and trees made of two
// vertical cylinders (trunk, crown: the plants.csv envelope itself), ray-cast per pixel
// centre into frames with the contract of sylva-render (frame.####.exr with R G B A, Z,
// class, instanceId and sylva:fingerprint; frame.####.png; cameras.json; classes.json) and
// a plants.csv. Everything here is independent of the writers' code.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

namespace writers_test {

struct Tree {
  uint32_t id = 0;
  std::string species = "oak";
  double x = 0, z = 0;
  double trunk_radius = 0.3, crown_radius = 1.5, crown_bottom = 2, crown_top = 6;
};

struct Camera {
  glm::dvec3 position{0, 1.5, 0};
  double yaw = 0, pitch = 0;  // degrees; yaw 0 looks along +z, 90 along +x
  glm::dmat4 world_from_cv() const;
  glm::dmat4 world_from_gl() const;
};

struct Scene {
  std::vector<Tree> trees;
  bool ground = true;
  // A fronto-parallel wall z = wall_z (when set) instead of the ground: the flow tests' plane.
  bool wall = false;
  double wall_z = 10;
};

struct Hit {
  double depth = INFINITY;  // planar
  uint32_t cls = 0;         // 0 sky, 1 terrain, 2 bark, 3 leaves
  uint32_t instance = 0xffffffffu;
  glm::dvec3 point{0.0};
};

inline constexpr int kWidth = 160, kHeight = 120;
inline constexpr double kFx = 110, kFy = 110, kCx = 80, kCy = 60;

Hit cast(const Scene& s, const Camera& c, double u, double v);

// Writes the shot folder `dir` (frames numbered from 1) and, beside it, plants.csv and a
// recipe `recipe.yaml` (render.camera.mode `mode`, render.frames 1-N, dataset `extra` lines).
// `edit` (when given) may change a frame's instanceId channel before it is written.
using InstanceEdit = std::function<void(int frame, std::vector<uint32_t>& instance)>;
void write_shot(const std::filesystem::path& dir, const Scene& s, const std::vector<Camera>& cams,
                const std::string& mode = "file", const std::string& dataset_yaml = "",
                const InstanceEdit& edit = {});

std::filesystem::path bin_dir();
std::filesystem::path fresh_dir(const std::string& name);
// Runs `sylva-dataset <args>`, output to <log>; returns the exit code.
int run_dataset(const std::string& args, const std::filesystem::path& log);
std::string read_text(const std::filesystem::path& file);

// Image readers (OIIO): PNG as 8- or 16-bit values, EXR channel by name.
std::vector<uint32_t> read_png_values(const std::filesystem::path& file, int& w, int& h,
                                      int& channels);
std::vector<float> read_exr_channel(const std::filesystem::path& file, const std::string& name,
                                    int& w, int& h);

}  // namespace writers_test
