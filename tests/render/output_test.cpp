// The dataset contract: tone mapping, channel names and header attributes as external tools
// read them, cameras.json, classes.json.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>
#include <Imath/half.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <set>

#include "render_helpers.h"

using namespace render_test;
namespace fs = std::filesystem;

namespace {

// A constant equirectangular sky.
void write_constant_hdri(const fs::path& file, float r, float g, float b) {
  const int w = 64, h = 32;
  std::vector<float> px(static_cast<size_t>(w) * h * 3);
  for (size_t i = 0; i < px.size(); i += 3) px[i] = r, px[i + 1] = g, px[i + 2] = b;
  auto out = OIIO::ImageOutput::create(file.string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(w, h, 3, OIIO::TypeDesc::FLOAT);
  ASSERT_TRUE(out->open(file.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, px.data()));
  out->close();
}

const std::string kSmall = "--set render.width=160 --set render.height=90 ";

}  // namespace

TEST(render_output, tone_mapping_of_a_constant_sky_equals_the_formula) {
  fs::path dir = fresh_dir("tonemap");
  const float sky[3] = {0.8f, 0.25f, 3.5f};
  write_constant_hdri(dir / "constant.exr", sky[0], sky[1], sky[2]);
  const double exposure = 0.75, gamma = 2.2;
  ASSERT_EQ(run_render("--scene " + scene_file("plane") + " " + kSmall +
                           "--set render.camera.mode=fixed --set render.camera.start_pitch=80 "
                           // the scattering term adds light to the sky: this checks the tone map
                           "--set render.scattering.enabled=false "
                           "--set render.exposure=0.75 --set render.hdri=" + (dir / "constant.exr").string() +
                           " -o " + (dir / "shot").string(), "", dir / "log.txt"), 0)
      << read_bytes(dir / "log.txt");
  ExrFrame f = read_exr(dir / "shot/frame.0001.exr");
  int pw = 0, ph = 0;
  std::vector<uint8_t> png = read_png_rgb(dir / "shot/frame.0001.png", pw, ph);
  ASSERT_EQ(pw, 160);
  ASSERT_EQ(ph, 90);
  for (int c = 0; c < 3; ++c) {
    const float hdr = float(Imath::half(sky[c]));  // the colour channels are half
    const int expected = static_cast<int>(
        std::lround(255.0 * std::pow(1.0 - std::exp(-exposure * hdr), 1.0 / gamma)));
    for (size_t i = 0; i < f.cls.size(); ++i) {
      ASSERT_EQ(f.cls[i], 0u) << "pixel " << i << " is not sky";
      ASSERT_EQ(f.rgba[i * 4 + c], hdr) << "channel " << c << " pixel " << i;
      ASSERT_EQ(f.rgba[i * 4 + 3], 1.0f);
      ASSERT_LE(std::abs(int(png[i * 3 + c]) - expected), 1)
          << "channel " << c << " pixel " << i << ": " << int(png[i * 3 + c]) << " vs " << expected;
    }
  }
}

TEST(render_output, exrheader_and_oiiotool_read_the_documented_channels) {
  fs::path dir = fresh_dir("tools");
  ASSERT_EQ(run_render("--scene " + scene_file("forest-small", 5) + " " + kSmall + "--frames 2-3 --seed 5 -o " +
                           dir.string(),
                       "", dir / "log.txt"), 0)
      << read_bytes(dir / "log.txt");
  for (const char* name : {"frame.0002.exr", "frame.0003.exr"}) {
    fs::path exr = dir / name;
    int status = -1;
    std::string header = capture("exrheader " + exr.string() + " 2>&1", &status);
    ASSERT_EQ(status, 0) << header;
    for (const char* needle :
         {"R, 16-bit floating-point", "G, 16-bit floating-point", "B, 16-bit floating-point",
          "A, 16-bit floating-point", "Z, 32-bit floating-point", "N.X, 16-bit floating-point",
          "N.Y, 16-bit floating-point", "N.Z, 16-bit floating-point", "class, 32-bit unsigned integer",
          "instanceId, 32-bit unsigned integer", "compression (type compression): zip",
          "worldToCamera (type m44f)", "worldToNDC (type m44f)", "sylva:focalLength (type v2f)",
          "sylva:principalPoint (type v2f)", "sylva:frame (type int)", "sylva:seed (type string): \"5\"",
          "sylva:recipeHash (type string)", "sylva:generator (type string): \"sylva",
          "sylva:fingerprint (type string)"})
      EXPECT_NE(header.find(needle), std::string::npos) << "exrheader lacks '" << needle << "':\n" << header;
    std::string info = capture("oiiotool --info -v " + exr.string() + " 2>&1", &status);
    ASSERT_EQ(status, 0) << info;
    EXPECT_NE(info.find("10 channel"), std::string::npos) << info;
    for (const char* ch : {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "class", "instanceId"})
      EXPECT_NE(info.find(ch), std::string::npos) << ch << " missing in:\n" << info;
    EXPECT_NE(info.find("worldToNDC"), std::string::npos) << info;
  }
  // header attributes through OIIO: frame number, intrinsics match cameras.json
  auto in = OIIO::ImageInput::open((dir / "frame.0003.exr").string());
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().get_int_attribute("sylva:frame"), 3);
  nlohmann::json cams = nlohmann::json::parse(read_bytes(dir / "cameras.json"));
  ASSERT_EQ(cams["frames"].size(), 2u);
  const auto& c3 = cams["frames"][1];
  EXPECT_EQ(c3["frame"], 3);
  EXPECT_EQ(c3["file"], "frame.0003.exr");
  const float* focal = static_cast<const float*>(in->spec().find_attribute("sylva:focalLength")->data());
  EXPECT_FLOAT_EQ(focal[0], float(c3["fx"].get<double>()));
  // OpenCV and OpenGL camera-to-world share the position and differ in the y, z axes
  for (int r = 0; r < 3; ++r) {
    EXPECT_DOUBLE_EQ(c3["world_from_camera_opencv"][r][3].get<double>(),
                     c3["world_from_camera_opengl"][r][3].get<double>());
    EXPECT_DOUBLE_EQ(c3["world_from_camera_opencv"][r][2].get<double>(),
                     -c3["world_from_camera_opengl"][r][2].get<double>());
  }
  // worldToCamera maps the camera position to the origin (OpenEXR: +z forward)
  const float* w2c = static_cast<const float*>(in->spec().find_attribute("worldToCamera")->data());
  double p[3] = {c3["pose"]["position"][0], c3["pose"]["position"][1], c3["pose"]["position"][2]};
  for (int col = 0; col < 3; ++col) {
    double v = w2c[12 + col];
    for (int k = 0; k < 3; ++k) v += p[k] * w2c[k * 4 + col];
    EXPECT_NEAR(v, 0, 1e-3);
  }
  nlohmann::json legend = nlohmann::json::parse(read_bytes(dir / "classes.json"));
  ASSERT_EQ(legend["classes"].size(), 9u);
  EXPECT_EQ(legend["classes"][0]["name"], "sky");
  EXPECT_EQ(legend["classes"][2]["name"], "bark");
  // a random camera in a forest sees several classes
  ExrFrame f = read_exr(dir / "frame.0002.exr");
  std::set<uint32_t> classes(f.cls.begin(), f.cls.end());
  EXPECT_GE(classes.size(), 2u);
}

TEST(render_output, invalid_input_exits_2_and_writes_nothing) {
  fs::path dir = fresh_dir("invalid");
  const std::string plane = scene_file("plane");
  std::FILE* junk = std::fopen((dir / "junk.sylvascene").c_str(), "wb");
  std::fputs("not a scene\n", junk);
  std::fclose(junk);
  EXPECT_EQ(run_render("--scene " + (dir / "junk.sylvascene").string() + " -o " + (dir / "a").string()), 2);
  EXPECT_EQ(run_render("--set render.quality=medium -o " + (dir / "b").string()), 2);
  EXPECT_EQ(run_render("--scene " + plane + " --frames 3-1 -o " + (dir / "c").string()), 2);
  EXPECT_EQ(run_render("--scene " + plane + " --set render.hdri=/nonexistent.exr -o " + (dir / "d").string()), 3);
  EXPECT_EQ(run_render("-o " + (dir / "e").string()), 2);  // no scene
  EXPECT_EQ(run_render("--scene " + plane + " --frames 1-4 --chunk 3/2 -o " + (dir / "f").string()), 2);
  // a material set naming a map outside its folder (issue 15, defect 6)
  fs::create_directories(dir / "set");
  std::FILE* set = std::fopen((dir / "set/materials.json").c_str(), "wb");
  std::fputs("{\"sylva_materials\": 1, \"materials\": [{\"name\": \"terrain\", \"kind\": \"terrain\", "
             "\"width\": 4, \"height\": 4, \"tileable\": true, \"maps\": {\"albedo\": \"../../../etc/passwd\"}, "
             "\"base_color_factor\": [1, 1, 1, 1], \"metallic_factor\": 0, \"roughness_factor\": 1, "
             "\"alpha_mode\": \"OPAQUE\", \"alpha_cutoff\": 0.5, \"double_sided\": false, \"specular\": 0, "
             "\"translucency_factor\": 0}]}\n", set);
  std::fclose(set);
  EXPECT_EQ(run_render("--scene " + plane + " --materials " + (dir / "set/materials.json").string() + " -o " +
                           (dir / "g").string(), "", dir / "g.log"), 2);
  EXPECT_NE(read_bytes(dir / "g.log").find("materials.json"), std::string::npos) << read_bytes(dir / "g.log");
  EXPECT_NE(read_bytes(dir / "g.log").find("'terrain'"), std::string::npos) << read_bytes(dir / "g.log");
  for (const char* d : {"a", "b", "c", "d", "e", "f", "g"}) EXPECT_FALSE(fs::exists(dir / d)) << d;
}

// Frames are written beside the next frame's render (FrameWriter): a write that fails still
// fails the run (exit 3, naming the file), the frame before it is complete on disk, no frame
// after it is written, and no temporary is left behind.
TEST(render_output, a_frame_that_cannot_be_written_fails_the_run_after_the_frames_before_it) {
  fs::path dir = fresh_dir("unwritable");
  const fs::path out = dir / "shot";
  // a non-empty directory where frame 2's EXR goes: the rename onto it fails
  fs::create_directories(out / "frame.0002.exr" / "occupied");
  const std::string args = "--scene " + scene_file("plane") + " " + kSmall +
                           "--set render.camera.mode=fixed --frames 1-3 -o " + out.string();
  EXPECT_EQ(run_render(args, "", dir / "log.txt"), 3) << read_bytes(dir / "log.txt");
  EXPECT_NE(read_bytes(dir / "log.txt").find("frame.0002.exr"), std::string::npos) << read_bytes(dir / "log.txt");
  const ExrFrame first = read_exr(out / "frame.0001.exr");
  EXPECT_EQ(first.width, 160);
  EXPECT_TRUE(fs::is_regular_file(out / "frame.0001.png"));
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(out)) names.insert(e.path().filename().string());
  const std::set<std::string> expected = {"classes.json", "frame.0001.exr", "frame.0001.png", "frame.0002.exr"};
  EXPECT_EQ(names, expected);  // no frame 3, no cameras.json, no temporary
  EXPECT_TRUE(fs::is_directory(out / "frame.0002.exr"));
  // the last frame's write failing fails the run too (after the loop, not in a destructor)
  const std::string last = "--scene " + scene_file("plane") + " " + kSmall +
                           "--set render.camera.mode=fixed --frames 1-2 -o " + out.string();
  EXPECT_EQ(run_render(last, "", dir / "log1.txt"), 3) << read_bytes(dir / "log1.txt");
  // the same run without the obstacle renders every frame, and frame 1 is the one kept
  fs::remove_all(out / "frame.0002.exr");
  EXPECT_EQ(run_render(args, "", dir / "log2.txt"), 0) << read_bytes(dir / "log2.txt");
  EXPECT_NE(read_bytes(dir / "log2.txt").find("frame 1: up to date"), std::string::npos) << read_bytes(dir / "log2.txt");
  for (const char* f : {"frame.0002.exr", "frame.0003.exr", "cameras.json"}) EXPECT_TRUE(fs::exists(out / f)) << f;
}
