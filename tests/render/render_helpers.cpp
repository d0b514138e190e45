#include "render_helpers.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/support/render_scenes.h"
#include "tests/support/run_command.h"
#include "tests/support/scratch_dir.h"

namespace render_test {

namespace fs = std::filesystem;

fs::path bin_dir() {
  const char* d = std::getenv("SYLVA_BIN_DIR");
  return d ? fs::path(d) : fs::path(SYLVA_BINARY_DIR) / "bin";
}

fs::path fresh_dir(const std::string& name) {
  return sylva::test::scratch_dir("render_test/" + name);
}

std::string scene_file(const std::string& name, uint64_t seed) {
  static std::map<std::pair<std::string, uint64_t>, std::string> written;
  auto it = written.find({name, seed});
  if (it != written.end()) return it->second;
  const fs::path dir = fresh_dir("scene_" + name + "_" + std::to_string(seed));
  const fs::path file = sylva::test::write_scene_dataset(sylva::test::named_scene(name, seed), dir);
  return written[{name, seed}] = file.string();
}

int run_render(const std::string& args, const std::string& env, const fs::path& log) {
  std::string cmd = env + (env.empty() ? "" : " ") + (bin_dir() / "sylva-render").string() + " " + args;
  cmd += log.empty() ? " >/dev/null 2>&1" : " >" + log.string() + " 2>&1";
  int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

ExrFrame read_exr(const fs::path& file) {
  ExrFrame f;
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) {
    ADD_FAILURE() << "cannot open " << file << ": " << OIIO::geterror();
    return f;
  }
  const OIIO::ImageSpec& spec = in->spec();
  f.width = spec.width, f.height = spec.height;
  for (int c = 0; c < spec.nchannels; ++c) f.channels.push_back(spec.channel_name(c));
  const size_t n = static_cast<size_t>(f.width) * f.height;
  auto read_float = [&](const char* name, int count, std::vector<float>& out) {
    int first = spec.channelindex(name);
    if (first < 0) { ADD_FAILURE() << file << ": no channel " << name; return; }
    out.resize(n * count);
    // channels of one group are adjacent in OIIO's order (R G B A, N.X N.Y N.Z)
    EXPECT_TRUE(in->read_image(0, 0, first, first + count, OIIO::TypeDesc::FLOAT, out.data())) << in->geterror();
  };
  auto read_uint = [&](const char* name, std::vector<uint32_t>& out) {
    int c = spec.channelindex(name);
    if (c < 0) { ADD_FAILURE() << file << ": no channel " << name; return; }
    out.resize(n);
    EXPECT_TRUE(in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::UINT32, out.data())) << in->geterror();
  };
  read_float("R", 4, f.rgba);
  read_float("Z", 1, f.z);
  read_float("N.X", 3, f.normal);
  read_uint("class", f.cls);
  read_uint("instanceId", f.instance);
  EXPECT_EQ(spec.channelindex("G"), spec.channelindex("R") + 1);
  EXPECT_EQ(spec.channelindex("N.Y"), spec.channelindex("N.X") + 1);
  EXPECT_EQ(spec.channelindex("N.Z"), spec.channelindex("N.X") + 2);
  return f;
}

std::vector<uint8_t> read_png_rgb(const fs::path& file, int& width, int& height) {
  auto in = OIIO::ImageInput::open(file.string());
  std::vector<uint8_t> px;
  if (!in) { ADD_FAILURE() << "cannot open " << file; return px; }
  width = in->spec().width, height = in->spec().height;
  px.resize(static_cast<size_t>(width) * height * 3);
  EXPECT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  return px;
}

std::string read_bytes(const fs::path& file) {
  std::ifstream f(file, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string capture(const std::string& command, int* status) {
  std::string out;
  const int rc = sylva::test::run_command(command, &out);
  if (status) *status = rc;
  return out;
}

}  // namespace render_test
