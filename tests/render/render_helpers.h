#pragma once
// Helpers for the render image tests: run sylva-render, read frames back with OIIO.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace render_test {

std::filesystem::path bin_dir();
std::filesystem::path fresh_dir(const std::string& name);
// The test scene `name` (tests/support/render_scenes.h: plane, trunk, corner, leaf,
// leaf-shadowed, forest-small, ...) written as a real dataset (scene file + meshes), once
// per test process and seed; returns the scene file, for `sylva-render --scene`.
std::string scene_file(const std::string& name, uint64_t seed = 1);
// Runs `sylva-render <args>` with extra environment assignments ("LP_NUM_THREADS=1");
// returns the exit code. Output goes to <dir>/log.txt when `log` is given.
int run_render(const std::string& args, const std::string& env = "", const std::filesystem::path& log = {});

struct ExrFrame {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> rgba, z, normal;     // 4, 1, 3 per pixel
  std::vector<uint32_t> cls, instance;
  size_t at(int x, int y) const { return static_cast<size_t>(y) * width + x; }
};
ExrFrame read_exr(const std::filesystem::path& file);
std::vector<uint8_t> read_png_rgb(const std::filesystem::path& file, int& width, int& height);
std::string read_bytes(const std::filesystem::path& file);
// stdout of a shell command
std::string capture(const std::string& command, int* status = nullptr);

}  // namespace render_test
