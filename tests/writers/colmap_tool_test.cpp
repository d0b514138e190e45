// The written COLMAP models read by the real colmap (Debian's 3.8, CPU): model_analyzer
// counts, and SIFT features of the written images triangulated with the written poses held
// fixed (COLMAP FAQ "Reconstruct sparse/dense model from known camera poses").
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <regex>
#include <sstream>
#include <vector>

#include "synthetic_shot.h"

namespace {

namespace fs = std::filesystem;
using namespace writers_test;

bool have_colmap() { return std::system("command -v colmap >/dev/null 2>&1") == 0; }

// Runs a shell command with its output in `log`; returns the exit code. colmap logs through
// glog, which writes its files to /tmp unless told a folder: they go beside `log`, into the
// scratch folder, so they are kept with it when the test fails.
int shell(const std::string& cmd, const fs::path& log) {
  const std::string glog = "export GLOG_log_dir='" + log.parent_path().string() + "'; ";
  const int status = std::system(("(" + glog + cmd + ") >" + log.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

double analyzer_value(const std::string& text, const std::string& key) {
  const std::regex re(key + ":\\s*([0-9.eE+-]+)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) {
    ADD_FAILURE() << "model_analyzer printed no '" << key << "':\n" << text;
    return -1;
  }
  return std::stod(m[1]);
}

size_t data_lines(const fs::path& f) {
  std::istringstream in(read_text(f));
  std::string line;
  size_t n = 0;
  while (std::getline(in, line)) n += !line.empty() && line[0] != '#';
  return n;
}

TEST(writers_colmap_tool, model_analyzer_reads_the_text_and_the_binary_model) {
  if (!have_colmap()) GTEST_SKIP() << "colmap is not installed";
  const fs::path root = fresh_dir("analyzer");
  const fs::path dir = root / "render" / "main";
  Scene s;
  s.trees = {{5, "oak", -2.5, 9, 0.35, 1.6, 2.2, 6.5}, {17, "pine", 2.0, 13, 0.3, 1.2, 1.5, 8}};
  std::vector<Camera> cams;
  for (int i = 0; i < 4; ++i) cams.push_back({{0.2 * i, 1.5, 0.3 * i}, 3.0 * i, -4});
  write_shot(dir, s, cams, "file", "  formats: [colmap]\n  points_per_frame: 400\n");
  ASSERT_EQ(
      run_dataset("--recipe " + (root / "render" / "recipe.yaml").string() + " -o " + dir.string(),
                  root / "log.txt"),
      0)
      << read_text(root / "log.txt");
  const fs::path sparse = dir / "colmap" / "sparse" / "0";
  const size_t points = data_lines(sparse / "points3D.txt");
  ASSERT_GT(points, 300u);
  // binary (colmap reads cameras.bin when it is there) and text alone
  const fs::path text_only = root / "text";
  fs::create_directories(text_only);
  for (const char* f : {"cameras.txt", "images.txt", "points3D.txt"})
    fs::copy_file(sparse / f, text_only / f);
  for (const fs::path& model : {sparse, text_only}) {
    const fs::path log = root / "analyzer.txt";
    ASSERT_EQ(shell("colmap model_analyzer --path " + model.string(), log), 0) << read_text(log);
    const std::string out = read_text(log);
    EXPECT_EQ(analyzer_value(out, "Cameras"), 1) << model;
    EXPECT_EQ(analyzer_value(out, "Images"), 4) << model;
    EXPECT_EQ(analyzer_value(out, "Registered images"), 4) << model;
    EXPECT_EQ(analyzer_value(out, "Points"), double(points)) << model;
    EXPECT_LT(analyzer_value(out, "Mean reprojection error"), 1e-6)
        << model << ": observations are exact projections";
    EXPECT_GT(analyzer_value(out, "Mean track length"), 1.5) << model;
  }
}

// A 10-frame camera path over recipes/ci.yaml rendered by the pipeline at 640x360, its model
// written by sylva-dataset; colmap's own SIFT features, matched exhaustively, triangulated
// with our poses and intrinsics fixed: the images and the poses agree within a pixel.
TEST(writers_colmap_tool,
     sift_points_triangulated_with_the_written_poses_reproject_within_a_pixel) {
  if (!have_colmap()) GTEST_SKIP() << "colmap is not installed";
  if (std::system("command -v sqlite3 >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "sqlite3 is not installed";
  const fs::path bin = bin_dir();
  for (const char* exe :
       {"sylva", "sylva-lsystem", "sylva-mesh", "sylva-terrain", "sylva-ecosystem",
        "sylva-quadtree", "sylva-materials", "sylva-render", "sylva-dataset"})
    if (!fs::exists(bin / exe)) GTEST_SKIP() << exe << " is not built";
  const fs::path dir = fresh_dir("sfm");
  const fs::path src = SYLVA_SOURCE_DIR;
  // an arc over the 20 m forest, looking at its middle
  std::ofstream(dir / "keys.yaml")
      << "keyframes:\n"
         "  - frame: 1\n    position: [-9, 7, -6]\n    look_at: [0, 1, 0]\n"
         "  - frame: 10\n    position: [-6, 7, -9]\n    look_at: [0, 1, 0]\n";
  std::ofstream(dir / "ci-path.yaml")
      << "sylva_recipe: 1\ninclude: " << (src / "recipes/ci.yaml").string()
      << "\nname: ci-path\nrender:\n  width: 640\n  height: 360\n  frames: \"1-10\"\n"
         "  shot: path\n  camera:\n    mode: file\n    file: keys.yaml\n"
         "dataset:\n  formats: [colmap, nerf]\n";
  const fs::path data = dir / "data";
  const fs::path log = dir / "log.txt";
  ASSERT_EQ(shell(bin.string() + "/sylva run " + (dir / "ci-path.yaml").string() + " -o " +
                      data.string() + " --skip export --threads 2 -q",
                  log),
            0)
      << read_text(log);
  const fs::path shot = data / "render" / "path";
  ASSERT_EQ(shell(bin.string() + "/sylva-dataset --recipe " + (data / "recipe.lock.yaml").string() +
                      " --plants " + (data / "ecosystem" / "plants.csv").string() + " -o " +
                      shot.string() + " --threads 2",
                  log),
            0)
      << read_text(log);
  const fs::path images = shot / "colmap" / "images", sparse = shot / "colmap" / "sparse" / "0";
  const std::string db = (dir / "database.db").string();
  const std::string env = "QT_QPA_PLATFORM=offscreen ";
  ASSERT_EQ(shell(env + "colmap feature_extractor --database_path " + db + " --image_path " +
                      images.string() +
                      " --ImageReader.camera_model PINHOLE --ImageReader.single_camera 1"
                      " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads 2",
                  log),
            0)
      << read_text(log);
  // the known-poses model: our cameras and poses, no 2D points (the database's keypoints
  // replace them), no 3D points, each image under the id the database gave its name
  // (feature_extractor numbers images in the order its reader threads finish them)
  std::map<std::string, std::string> db_id;
  {
    const fs::path ids = dir / "ids.txt";
    ASSERT_EQ(shell("sqlite3 -separator ' ' " + db + " 'SELECT image_id, name FROM images'", ids),
              0)
        << read_text(ids);
    std::istringstream in(read_text(ids));
    std::string id, name;
    while (in >> id >> name) db_id[name] = id;
    ASSERT_EQ(db_id.size(), 10u) << read_text(ids);
  }
  const fs::path known = dir / "known", tri = dir / "triangulated";
  fs::create_directories(known);
  fs::create_directories(tri);
  fs::copy_file(sparse / "cameras.txt", known / "cameras.txt");
  {
    std::istringstream in(read_text(sparse / "images.txt"));
    std::ofstream out(known / "images.txt");
    std::string line;
    bool pose = true;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == '#') continue;
      if (pose) {
        std::istringstream f(line);
        std::vector<std::string> v;
        for (std::string w; f >> w;) v.push_back(w);
        ASSERT_EQ(v.size(), 10u) << line;
        ASSERT_TRUE(db_id.count(v[9])) << v[9];
        v[0] = db_id[v[9]];
        for (size_t k = 0; k < v.size(); ++k) out << (k ? " " : "") << v[k];
      }
      out << "\n";
      pose = !pose;
    }
  }
  std::ofstream(known / "points3D.txt") << "";
  ASSERT_EQ(shell(env + "colmap exhaustive_matcher --database_path " + db +
                      " --SiftMatching.use_gpu 0 --SiftMatching.num_threads 2",
                  log),
            0)
      << read_text(log);
  ASSERT_EQ(shell(env + "colmap point_triangulator --database_path " + db + " --image_path " +
                      images.string() + " --input_path " + known.string() + " --output_path " +
                      tri.string() +
                      " --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0"
                      " --Mapper.ba_refine_extra_params 0 --Mapper.num_threads 2",
                  log),
            0)
      << read_text(log);
  ASSERT_EQ(shell("colmap model_analyzer --path " + tri.string(), log), 0) << read_text(log);
  const std::string out = read_text(log);
  EXPECT_EQ(analyzer_value(out, "Registered images"), 10);
  EXPECT_GT(analyzer_value(out, "Points"), 200) << out;
  const double error = analyzer_value(out, "Mean reprojection error");
  EXPECT_LE(error, 1.0) << out;
  std::cout << "colmap point_triangulator with the written poses: " << analyzer_value(out, "Points")
            << " points, mean reprojection error " << error << " px\n";
}

}  // namespace
