// The dataset writers on analytic shots (synthetic_shot.h): every format read back by code
// independent of the writers and compared with the scene that was ray-cast.
#include "stages/dataset/writers.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/gtc/quaternion.hpp>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "synthetic_shot.h"

namespace {

namespace fs = std::filesystem;
using namespace writers_test;
using nlohmann::json;

Scene forest() {
  Scene s;
  s.trees = {{5, "oak", -2.5, 9, 0.35, 1.6, 2.2, 6.5},  {17, "pine", 2.0, 13, 0.3, 1.2, 1.5, 8},
             {42, "oak", 0.2, 19, 0.4, 2.0, 2.5, 7.5},  {99, "birch", -5.5, 16, 0.25, 1.0, 2, 5},
             {230, "pine", 4.5, 8, 0.3, 1.1, 1.8, 6.0}, {231, "birch", 7.0, 25, 0.3, 1.5, 2, 6}};
  return s;
}

// A camera path: forward along +z with a slow turn.
std::vector<Camera> path(int frames) {
  std::vector<Camera> c;
  for (int i = 0; i < frames; ++i) c.push_back({{0.15 * i, 1.5, 0.4 * i}, 4.0 * i - 6, -3});
  return c;
}

struct Shot {
  fs::path root, dir;
  int rc = -1;
  std::string log;
};

Shot make_shot(const std::string& name, const Scene& s, const std::vector<Camera>& cams,
               const std::string& mode = "file", const std::string& dataset_yaml = "",
               const std::string& extra = "") {
  Shot shot;
  shot.root = fresh_dir(name);
  shot.dir = shot.root / "render" / "main";
  write_shot(shot.dir, s, cams, mode, dataset_yaml);
  const fs::path log = shot.root / "log.txt";
  shot.rc = run_dataset("--recipe " + (shot.dir.parent_path() / "recipe.yaml").string() +
                            " --plants " + (shot.dir.parent_path() / "plants.csv").string() +
                            " -o " + shot.dir.string() + " " + extra,
                        log);
  shot.log = read_text(log);
  return shot;
}

// The one forest shot most tests read (written once per process).
const Shot& forest_shot() {
  static const Shot shot =
      make_shot("forest", forest(), path(6), "file", "  points_per_frame: 300\n");
  return shot;
}

json read_json(const fs::path& f) { return json::parse(read_text(f)); }

std::string frame_name(const char* stem, int frame, const char* ext) {
  char b[64];
  std::snprintf(b, sizeof b, "%s.%04d%s", stem, frame, ext);
  return b;
}

// ---- an independent COCO RLE decoder ---------------------------------------------------
// Column-major runs, background first (pycocotools' rleDecode): returns the mask row-major.
std::vector<uint8_t> decode_rle(const std::vector<uint32_t>& counts, int h, int w) {
  std::vector<uint8_t> m(size_t(h) * w, 0);
  size_t k = 0;
  uint8_t value = 0;
  for (uint32_t c : counts) {
    for (uint32_t i = 0; i < c; ++i, ++k) {
      if (k >= m.size()) {
        ADD_FAILURE() << "RLE runs exceed h*w";
        return m;
      }
      const size_t x = k / h, y = k % h;
      m[y * w + x] = value;
    }
    value = !value;
  }
  EXPECT_EQ(k, m.size()) << "RLE runs must sum to h*w";
  return m;
}

TEST(writers_coco, rle_decodes_to_the_instance_mask_pixel_for_pixel_and_bbox_area_agree) {
  const Shot& shot = forest_shot();
  ASSERT_EQ(shot.rc, 0) << shot.log;
  const json coco = read_json(shot.dir / "coco.json");
  const json inst = read_json(shot.dir / "masks" / "instances.json");
  std::map<uint32_t, uint32_t> value_of;  // plant id -> mask value
  for (const auto& e : inst["instances"])
    value_of[e["instance_id"].get<uint32_t>()] = e["value"].get<uint32_t>();
  std::map<std::string, int> species_cat;
  for (const auto& c : coco["categories"])
    species_cat[c["name"].get<std::string>()] = c["id"].get<int>();
  ASSERT_EQ(coco["images"].size(), 6u);
  std::map<int, std::vector<json>> by_image;
  for (const auto& a : coco["annotations"]) by_image[a["image_id"].get<int>()].push_back(a);
  const Scene s = forest();
  const std::vector<Camera> cams = path(6);
  size_t checked = 0;
  for (int frame = 1; frame <= 6; ++frame) {
    int w = 0, h = 0, ch = 0;
    const std::vector<uint32_t> mask =
        read_png_values(shot.dir / "masks" / frame_name("instance", frame, ".png"), w, h, ch);
    ASSERT_EQ(w, kWidth);
    ASSERT_EQ(ch, 1);
    // the ground truth's trees in this frame, from the ray-cast scene
    std::map<uint32_t, size_t> truth;
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const Hit hit = cast(s, cams[frame - 1], x + 0.5, y + 0.5);
        if (hit.instance < (1u << 30)) ++truth[hit.instance];
      }
    ASSERT_EQ(by_image[frame].size(), truth.size())
        << "one annotation per visible tree, frame " << frame;
    for (const json& a : by_image[frame]) {
      const uint32_t id = a["attributes"]["instance_id"].get<uint32_t>();
      ASSERT_TRUE(truth.count(id));
      const auto& seg = a["segmentation"];
      ASSERT_EQ(seg["size"], json({kHeight, kWidth}));
      const std::vector<uint8_t> m =
          decode_rle(seg["counts"].get<std::vector<uint32_t>>(), kHeight, kWidth);
      int x0 = kWidth, y0 = kHeight, x1 = -1, y1 = -1;
      size_t area = 0;
      for (int y = 0; y < kHeight; ++y)
        for (int x = 0; x < kWidth; ++x) {
          const size_t p = size_t(y) * kWidth + x;
          ASSERT_EQ(m[p] == 1, mask[p] == value_of.at(id))
              << "frame " << frame << " tree " << id << " at " << x << "," << y;
          if (m[p])
            ++area, x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y),
                    y1 = std::max(y1, y);
        }
      EXPECT_EQ(area, truth[id]);
      EXPECT_EQ(a["area"].get<size_t>(), area);
      EXPECT_EQ(a["bbox"], json({x0, y0, x1 - x0 + 1, y1 - y0 + 1}));
      EXPECT_EQ(a["iscrowd"], 0);
      const Tree& t =
          *std::find_if(s.trees.begin(), s.trees.end(), [&](const Tree& q) { return q.id == id; });
      EXPECT_EQ(a["category_id"].get<int>(), species_cat.at(t.species));
      EXPECT_EQ(a["attributes"]["species"], t.species);
      EXPECT_NEAR(a["attributes"]["distance_to_camera"].get<double>(),
                  glm::length(cams[frame - 1].position - glm::dvec3(t.x, 0, t.z)), 1e-9);
      const double vf = a["attributes"]["visible_fraction"].get<double>();
      EXPECT_GT(vf, 0.0);
      EXPECT_LE(vf, 1.0);
      ++checked;
    }
  }
  EXPECT_GT(checked, 12u);
}

TEST(writers_masks, semantic_and_instance_masks_match_the_ground_truth) {
  const Shot& shot = forest_shot();
  ASSERT_EQ(shot.rc, 0) << shot.log;
  const json inst = read_json(shot.dir / "masks" / "instances.json");
  std::vector<uint32_t> ids;
  for (const auto& e : inst["instances"]) {
    EXPECT_EQ(e["value"].get<size_t>(), ids.size() + 1);
    EXPECT_EQ(e["class"], "tree");
    ids.push_back(e["instance_id"].get<uint32_t>());
  }
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end())) << "values in ascending plant id";
  const Scene s = forest();
  const std::vector<Camera> cams = path(6);
  std::set<uint32_t> seen;
  for (int frame = 1; frame <= 6; ++frame) {
    int w, h, ch;
    const auto sem =
        read_png_values(shot.dir / "masks" / frame_name("semantic", frame, ".png"), w, h, ch);
    const auto ins =
        read_png_values(shot.dir / "masks" / frame_name("instance", frame, ".png"), w, h, ch);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const Hit hit = cast(s, cams[frame - 1], x + 0.5, y + 0.5);
        const size_t p = size_t(y) * kWidth + x;
        ASSERT_EQ(sem[p], hit.cls);
        const uint32_t want =
            hit.instance < (1u << 30)
                ? uint32_t(std::lower_bound(ids.begin(), ids.end(), hit.instance) - ids.begin() + 1)
                : 0;
        ASSERT_EQ(ins[p], want);
        if (hit.instance < (1u << 30)) seen.insert(hit.instance);
      }
  }
  EXPECT_EQ(std::vector<uint32_t>(seen.begin(), seen.end()), ids)
      << "exactly the trees the shot shows";
}

TEST(writers_nerf, transforms_json_has_the_schema_and_reprojects_depth_onto_the_scene) {
  const Shot& shot = forest_shot();
  ASSERT_EQ(shot.rc, 0) << shot.log;
  const json t = read_json(shot.dir / "transforms.json");
  for (const char* k : {"fl_x", "fl_y", "cx", "cy", "k1", "k2", "p1", "p2"})
    ASSERT_TRUE(t[k].is_number()) << k;
  ASSERT_TRUE(t["w"].is_number_integer());
  ASSERT_TRUE(t["h"].is_number_integer());
  EXPECT_EQ(t["camera_model"], "OPENCV");
  EXPECT_FALSE(t.contains("applied_transform")) << "no transform is applied to the poses";
  const json cams_json = read_json(shot.dir / "cameras.json");
  const double fx = t["fl_x"], fy = t["fl_y"], cx = t["cx"], cy = t["cy"];
  ASSERT_EQ(t["frames"].size(), 6u);
  const Scene s = forest();
  const std::vector<Camera> cams = path(6);
  size_t checked = 0;
  for (size_t i = 0; i < 6; ++i) {
    const json& f = t["frames"][i];
    ASSERT_TRUE(f["file_path"].is_string());
    ASSERT_TRUE(fs::is_regular_file(shot.dir / f["file_path"].get<std::string>()));
    const fs::path depth_file = shot.dir / f["depth_file_path"].get<std::string>();
    ASSERT_TRUE(fs::is_regular_file(depth_file));
    glm::dmat4 m(1.0), cv(1.0);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) {
        m[c][r] = f["transform_matrix"][r][c].get<double>();
        cv[c][r] = cams_json["frames"][i]["world_from_camera_opencv"][r][c].get<double>();
      }
    int w, h, ch;
    const auto mm = read_png_values(depth_file, w, h, ch);
    ASSERT_EQ(w, kWidth);
    for (int y = 3; y < kHeight; y += 13)
      for (int x = 5; x < kWidth; x += 17) {
        const size_t p = size_t(y) * kWidth + x;
        const Hit hit = cast(s, cams[i], x + 0.5, y + 0.5);
        if (!std::isfinite(hit.depth) || hit.depth * 1000 > 65535) {
          EXPECT_EQ(mm[p], 0u) << "no depth: sky or beyond 65.535 m";
          continue;
        }
        const double z = mm[p] * 0.001;  // depth_unit_scale_factor
        EXPECT_NEAR(z, hit.depth, 0.0006);
        // OpenGL camera: x right, y up, looking down -z
        const glm::dvec3 gl((x + 0.5 - cx) / fx * z, -(y + 0.5 - cy) / fy * z, -z);
        const glm::dvec3 world = glm::dvec3(m * glm::dvec4(gl, 1.0));
        const glm::dvec3 via_cv =
            glm::dvec3(cv * glm::dvec4((x + 0.5 - cx) / fx * z, (y + 0.5 - cy) / fy * z, z, 1.0));
        EXPECT_LT(glm::length(world - via_cv), 1e-9) << "transform_matrix and cameras.json agree";
        EXPECT_LT(glm::length(world - hit.point), 0.002 * std::max(1.0, hit.depth))
            << "onto the scene's point";
        ++checked;
      }
  }
  EXPECT_GT(checked, 100u);
}

// ---- COLMAP readers written for the test --------------------------------------------------
struct Model {
  struct Cam {
    int model;
    uint64_t w, h;
    std::vector<double> params;
  };
  struct Img {
    double q[4], t[3];
    uint32_t camera;
    std::string name;
    std::vector<std::array<double, 2>> xy;
    std::vector<uint64_t> pid;
  };
  struct Pt {
    double xyz[3];
    uint8_t rgb[3];
    double error;
    std::vector<std::pair<uint32_t, uint32_t>> track;
  };
  std::map<uint32_t, Cam> cams;
  std::map<uint32_t, Img> imgs;
  std::map<uint64_t, Pt> pts;
};

std::vector<std::string> data_lines(const fs::path& f) {
  std::vector<std::string> out;
  std::istringstream in(read_text(f));
  std::string line;
  while (std::getline(in, line))
    if (line.empty() || line[0] != '#') out.push_back(line);
  return out;
}

Model read_text_model(const fs::path& d) {
  Model m;
  for (const std::string& l : data_lines(d / "cameras.txt")) {
    std::istringstream s(l);
    uint32_t id;
    std::string model;
    Model::Cam c;
    s >> id >> model >> c.w >> c.h;
    EXPECT_EQ(model, "PINHOLE");
    c.model = 1;
    double v;
    while (s >> v) c.params.push_back(v);
    m.cams[id] = c;
  }
  const auto il = data_lines(d / "images.txt");
  EXPECT_EQ(il.size() % 2, 0u);
  for (size_t i = 0; i + 1 < il.size(); i += 2) {
    std::istringstream s(il[i]);
    uint32_t id;
    Model::Img im;
    s >> id >> im.q[0] >> im.q[1] >> im.q[2] >> im.q[3] >> im.t[0] >> im.t[1] >> im.t[2] >>
        im.camera >> im.name;
    std::istringstream p(il[i + 1]);
    double x, y;
    long long pid;
    while (p >> x >> y >> pid)
      im.xy.push_back({x, y}), im.pid.push_back(pid < 0 ? ~0ull : uint64_t(pid));
    m.imgs[id] = im;
  }
  for (const std::string& l : data_lines(d / "points3D.txt")) {
    std::istringstream s(l);
    uint64_t id;
    Model::Pt p;
    int r, g, b;
    s >> id >> p.xyz[0] >> p.xyz[1] >> p.xyz[2] >> r >> g >> b >> p.error;
    p.rgb[0] = uint8_t(r), p.rgb[1] = uint8_t(g), p.rgb[2] = uint8_t(b);
    uint32_t im, idx;
    while (s >> im >> idx) p.track.push_back({im, idx});
    m.pts[id] = p;
  }
  return m;
}

template <class T>
T get(const std::string& b, size_t& o) {
  T v;
  EXPECT_LE(o + sizeof(T), b.size());
  std::memcpy(&v, b.data() + o, sizeof(T));
  o += sizeof(T);
  return v;
}

Model read_binary_model(const fs::path& d) {
  Model m;
  std::string b = read_text(d / "cameras.bin");
  size_t o = 0;
  for (uint64_t n = get<uint64_t>(b, o); n > 0; --n) {
    const uint32_t id = get<uint32_t>(b, o);
    Model::Cam c;
    c.model = get<int32_t>(b, o);
    c.w = get<uint64_t>(b, o), c.h = get<uint64_t>(b, o);
    EXPECT_EQ(c.model, 1);
    for (int k = 0; k < 4; ++k) c.params.push_back(get<double>(b, o));
    m.cams[id] = c;
  }
  EXPECT_EQ(o, b.size());
  b = read_text(d / "images.bin"), o = 0;
  for (uint64_t n = get<uint64_t>(b, o); n > 0; --n) {
    const uint32_t id = get<uint32_t>(b, o);
    Model::Img im;
    for (double& q : im.q) q = get<double>(b, o);
    for (double& t : im.t) t = get<double>(b, o);
    im.camera = get<uint32_t>(b, o);
    while (o < b.size() && b[o] != '\0') im.name += b[o++];
    ++o;
    for (uint64_t k = get<uint64_t>(b, o); k > 0; --k) {
      const double x = get<double>(b, o), y = get<double>(b, o);
      im.xy.push_back({x, y});
      im.pid.push_back(get<uint64_t>(b, o));
    }
    m.imgs[id] = im;
  }
  EXPECT_EQ(o, b.size());
  b = read_text(d / "points3D.bin"), o = 0;
  for (uint64_t n = get<uint64_t>(b, o); n > 0; --n) {
    const uint64_t id = get<uint64_t>(b, o);
    Model::Pt p;
    for (double& v : p.xyz) v = get<double>(b, o);
    for (uint8_t& c : p.rgb) c = get<uint8_t>(b, o);
    p.error = get<double>(b, o);
    for (uint64_t k = get<uint64_t>(b, o); k > 0; --k) {
      const uint32_t im = get<uint32_t>(b, o);
      p.track.push_back({im, get<uint32_t>(b, o)});
    }
    m.pts[id] = p;
  }
  EXPECT_EQ(o, b.size());
  return m;
}

TEST(writers_colmap, text_and_binary_models_agree_and_every_observation_reprojects_onto_its_point) {
  const Shot& shot = forest_shot();
  ASSERT_EQ(shot.rc, 0) << shot.log;
  const fs::path sparse = shot.dir / "colmap" / "sparse" / "0";
  const Model t = read_text_model(sparse), b = read_binary_model(sparse);
  // ---- the same numbers, exactly (text is shortest round-trip)
  ASSERT_EQ(t.cams.size(), 1u) << "one camera: every frame shares the intrinsics";
  ASSERT_EQ(b.cams.size(), 1u);
  EXPECT_EQ(t.cams.at(1).params, b.cams.at(1).params);
  EXPECT_EQ(t.cams.at(1).params, (std::vector<double>{kFx, kFy, kCx, kCy}));
  EXPECT_EQ(b.cams.at(1).w, uint64_t(kWidth));
  ASSERT_EQ(t.imgs.size(), 6u);
  ASSERT_EQ(b.imgs.size(), 6u);
  for (const auto& [id, im] : t.imgs) {
    const Model::Img& bi = b.imgs.at(id);
    for (int k = 0; k < 4; ++k) EXPECT_EQ(im.q[k], bi.q[k]);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(im.t[k], bi.t[k]);
    EXPECT_EQ(im.name, bi.name);
    EXPECT_EQ(im.name, frame_name("frame", int(id), ".png"));
    EXPECT_TRUE(fs::is_regular_file(shot.dir / "colmap" / "images" / im.name));
    EXPECT_EQ(im.xy, bi.xy);
    EXPECT_EQ(im.pid, bi.pid);
  }
  ASSERT_EQ(t.pts.size(), b.pts.size());
  ASSERT_GT(t.pts.size(), 600u);
  // ---- poses: the quaternion and t are cameras.json's world-to-camera (OpenCV)
  const std::vector<Camera> cams = path(6);
  for (const auto& [id, im] : t.imgs) {
    const glm::dquat q(im.q[0], im.q[1], im.q[2], im.q[3]);
    EXPECT_NEAR(glm::length(q), 1.0, 1e-12);
    EXPECT_GE(im.q[0], 0.0);
    const glm::dmat3 r = glm::mat3_cast(q);
    const glm::dmat4 cw = glm::inverse(cams[id - 1].world_from_cv());
    for (int c = 0; c < 3; ++c) {
      for (int rr = 0; rr < 3; ++rr) EXPECT_NEAR(r[c][rr], cw[c][rr], 1e-9);
      EXPECT_NEAR(im.t[c], cw[3][c], 1e-9);
    }
  }
  // ---- every track element names an observation of that point, which reprojects onto it
  const Scene s = forest();
  size_t multi = 0, observations = 0;
  for (const auto& [pid, p] : t.pts) {
    const Model::Pt& bp = b.pts.at(pid);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(p.xyz[k], bp.xyz[k]);
    EXPECT_EQ(p.track, bp.track);
    EXPECT_EQ(p.error, 0.0);
    ASSERT_GE(p.track.size(), 1u);
    multi += p.track.size() > 1;
    for (const auto& [im_id, idx] : p.track) {
      const Model::Img& im = t.imgs.at(im_id);
      ASSERT_LT(idx, im.pid.size());
      ASSERT_EQ(im.pid[idx], pid);
      const glm::dquat q(im.q[0], im.q[1], im.q[2], im.q[3]);
      const glm::dvec3 c = glm::mat3_cast(q) * glm::dvec3(p.xyz[0], p.xyz[1], p.xyz[2]) +
                           glm::dvec3(im.t[0], im.t[1], im.t[2]);
      ASSERT_GT(c.z, 0);
      EXPECT_NEAR(kFx * c.x / c.z + kCx, im.xy[idx][0], 0.01);
      EXPECT_NEAR(kFy * c.y / c.z + kCy, im.xy[idx][1], 0.01);
      // and the point is the scene surface that pixel sees
      const Hit hit = cast(s, cams[im_id - 1], im.xy[idx][0], im.xy[idx][1]);
      ASSERT_TRUE(std::isfinite(hit.depth));
      EXPECT_NEAR(hit.depth, c.z, std::max(0.03, 0.011 * c.z))
          << "depth agreement of a track (point " << pid << ")";
      ++observations;
    }
  }
  size_t listed = 0;
  for (const auto& [id, im] : t.imgs) listed += im.pid.size();
  EXPECT_EQ(listed, observations) << "images.txt lists exactly the tracks' observations";
  EXPECT_GT(multi, t.pts.size() / 2) << "a path shot's points are seen in several frames";
}

// ---- flow ----------------------------------------------------------------------------------

writers_test::Scene wall_scene() {
  Scene s;
  s.wall = true;
  s.wall_z = 10;
  return s;
}

sylva::dataset_writers::FrameData frame_of(const Scene& s, const Camera& c) {
  sylva::dataset_writers::FrameData f;
  f.width = kWidth, f.height = kHeight;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const Hit h = cast(s, c, x + 0.5, y + 0.5);
      f.z.push_back(float(h.depth));
      f.cls.push_back(h.cls);
      f.instance.push_back(h.instance);
    }
  return f;
}

sylva::dataset_writers::ShotCamera shot_camera(const Camera& c) {
  sylva::dataset_writers::ShotCamera s;
  s.width = kWidth, s.height = kHeight, s.fx = kFx, s.fy = kFy, s.cx = kCx, s.cy = kCy;
  s.world_from_cv = c.world_from_cv();
  s.cv_from_world = glm::inverse(s.world_from_cv);
  s.world_from_gl = c.world_from_gl();
  return s;
}

TEST(writers_flow, a_sideways_and_a_forward_move_past_a_plane_give_the_closed_form) {
  const Scene s = wall_scene();
  const Camera a{{0, 1.5, 0}, 0, 0};
  // sideways by 0.2 m along the camera's right (world -x): every point moves fx·0.2/10 px left
  const Camera b{{-0.2, 1.5, 0}, 0, 0};
  const auto fl = sylva::dataset_writers::compute_flow(frame_of(s, a), shot_camera(a),
                                                       frame_of(s, b), shot_camera(b), 0.01, 0.02);
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const size_t p = size_t(y) * kWidth + x;
      ASSERT_NEAR(fl.u[p], -kFx * 0.2 / 10, 2e-4);
      ASSERT_NEAR(fl.v[p], 0.0, 2e-4);
      ASSERT_EQ(fl.valid[p], x + 0.5 - 2.2 >= 0 ? 1 : 0) << x << "," << y << ": leaves the frame";
    }
  // forward by 2 m: u_b = cx + (u_a - cx)·10/8
  const Camera c{{0, 1.5, 2}, 0, 0};
  const auto ff = sylva::dataset_writers::compute_flow(frame_of(s, a), shot_camera(a),
                                                       frame_of(s, c), shot_camera(c), 0.01, 0.02);
  for (int y = 0; y < kHeight; y += 7)
    for (int x = 0; x < kWidth; x += 5) {
      const size_t p = size_t(y) * kWidth + x;
      const double ub = kCx + (x + 0.5 - kCx) * 10.0 / 8.0, vb = kCy + (y + 0.5 - kCy) * 10.0 / 8.0;
      ASSERT_NEAR(fl.u[p] * 0 + ff.u[p], ub - (x + 0.5), 2e-3);
      ASSERT_NEAR(ff.v[p], vb - (y + 0.5), 2e-3);
      ASSERT_EQ(ff.valid[p], ub >= 0 && ub < kWidth && vb >= 0 && vb < kHeight ? 1 : 0);
    }
}

TEST(writers_flow, points_hidden_in_the_next_frame_and_sky_are_invalid) {
  Scene s = wall_scene();
  s.trees = {{7, "oak", -1.0, 6, 0.4, 0.4, 4, 5}};  // a pole 6 m away, in front of the wall
  const Camera a{{0, 1.5, 0}, 0, 0}, b{{-0.6, 1.5, 0}, 0, 0};
  const auto fa = frame_of(s, a), fb = frame_of(s, b);
  const auto fl =
      sylva::dataset_writers::compute_flow(fa, shot_camera(a), fb, shot_camera(b), 0.01, 0.02);
  size_t occluded = 0, wrong = 0;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const size_t p = size_t(y) * kWidth + x;
      const Hit ha = cast(s, a, x + 0.5, y + 0.5);
      const glm::dvec3 cb = glm::dvec3(glm::inverse(b.world_from_cv()) * glm::dvec4(ha.point, 1.0));
      const double ub = kFx * cb.x / cb.z + kCx, vb = kFy * cb.y / cb.z + kCy;
      const bool inside = ub >= 0 && ub < kWidth && vb >= 0 && vb < kHeight;
      const Hit hb = cast(s, b, ub, vb);  // what b sees exactly where the point lands
      const bool hidden = inside && hb.depth < cb.z - 0.05;
      occluded += hidden;
      const bool want = inside && !hidden;
      // the writer looks b's depth up at the pixel the point falls in: edges of the pole may differ
      wrong += (fl.valid[p] == 1) != want;
      if (hidden && std::abs(hb.depth - 6) < 0.5 &&
          std::abs(cast(s, b, std::floor(ub) + 0.5, std::floor(vb) + 0.5).depth - hb.depth) <
              0.01) {
        ASSERT_EQ(fl.valid[p], 0) << "hidden behind the pole in b: " << x << "," << y;
      }
    }
  EXPECT_GT(occluded, 200u);
  EXPECT_LT(wrong, size_t(2 * kHeight)) << "only pixels at the pole's edges may disagree";
  // sky is never valid
  Scene open;
  open.ground = true;
  const Camera up{{0, 1.5, 0}, 0, 20};
  const auto fo = frame_of(open, up);
  const auto fs2 =
      sylva::dataset_writers::compute_flow(fo, shot_camera(up), fo, shot_camera(up), 0.01, 0.02);
  size_t sky = 0;
  for (size_t p = 0; p < fo.z.size(); ++p)
    if (!std::isfinite(fo.z[p])) {
      ++sky;
      ASSERT_EQ(fs2.valid[p], 0);
    }
  EXPECT_GT(sky, 1000u);
}

TEST(writers_flow, the_stage_writes_flow_for_a_camera_path_and_none_for_random_cameras) {
  const Scene s = wall_scene();
  const std::vector<Camera> cams = {
      {{0, 1.5, 0}, 0, 0}, {{-0.2, 1.5, 0}, 0, 0}, {{-0.4, 1.5, 0}, 0, 0}};
  const Shot shot = make_shot("flow_path", s, cams, "file", "  formats: [flow]\n");
  ASSERT_EQ(shot.rc, 0) << shot.log;
  EXPECT_FALSE(fs::exists(shot.dir / "flow" / "flow.0003.exr"))
      << "the last frame has no next frame";
  for (int f = 1; f <= 2; ++f) {
    int w, h;
    const auto u =
        read_exr_channel(shot.dir / "flow" / frame_name("flow", f, ".exr"), "flow.u", w, h);
    const auto v =
        read_exr_channel(shot.dir / "flow" / frame_name("flow", f, ".exr"), "flow.v", w, h);
    const auto valid =
        read_exr_channel(shot.dir / "flow" / frame_name("flow", f, ".exr"), "flow.valid", w, h);
    ASSERT_EQ(w, kWidth);
    for (size_t p = 0; p < u.size(); ++p) {
      ASSERT_NEAR(u[p], -2.2, 2e-4);
      ASSERT_NEAR(v[p], 0.0, 2e-4);
      ASSERT_TRUE(valid[p] == 0.f || valid[p] == 1.f);
    }
  }
  const Shot random = make_shot("flow_random", s, cams, "random", "  formats: [flow]\n");
  ASSERT_EQ(random.rc, 0) << random.log;
  EXPECT_FALSE(fs::exists(random.dir / "flow"));
  EXPECT_NE(random.log.find("flow: skipped"), std::string::npos) << random.log;
}

// ---- visible fraction ----------------------------------------------------------------------

TEST(writers_visibility, visible_fraction_counts_what_nearer_objects_and_the_frame_edge_hide) {
  using sylva::dataset_writers::Envelope;
  using sylva::dataset_writers::visible_fraction;
  const Tree far{3, "oak", 0.5, 14, 0.4, 1.5, 2, 6};
  auto env_of = [](const Tree& t) {
    return Envelope{{t.x, 0, t.z}, t.trunk_radius, t.crown_radius, t.crown_bottom, t.crown_top};
  };
  const Camera cam{{0, 2.5, 0}, 0, 0};
  // alone, in the frame: everything visible
  Scene alone;
  alone.ground = false;
  alone.trees = {far};
  EXPECT_DOUBLE_EQ(
      visible_fraction(env_of(far), far.id, shot_camera(cam), frame_of(alone, cam)).fraction(),
      1.0);
  // a nearer tree in front hides part of it: visible = its own pixels / its envelope's pixels
  Scene both = alone;
  both.trees.push_back({4, "pine", 0.0, 6, 0.3, 0.9, 1.5, 5});
  const auto fb = frame_of(both, cam), fa = frame_of(alone, cam);
  size_t own = 0, envelope = 0;
  for (size_t p = 0; p < fb.instance.size(); ++p)
    own += fb.instance[p] == far.id, envelope += fa.instance[p] == far.id;
  const auto v = visible_fraction(env_of(far), far.id, shot_camera(cam), fb);
  EXPECT_EQ(v.envelope_pixels, double(envelope));
  EXPECT_EQ(v.visible_pixels, double(own));
  EXPECT_LT(v.fraction(), 0.9);
  // half beyond the frame's left edge: about the fraction inside (the outside sampled every 4 px)
  const Camera side{{0, 2.5, 0}, -34, 0};
  const auto fs_ = frame_of(alone, side);
  size_t in = 0, total = 0;
  for (int y = -kHeight; y < 2 * kHeight; ++y)
    for (int x = -kWidth; x < 2 * kWidth; ++x) {
      const bool hit = cast(alone, side, x + 0.5, y + 0.5).instance == far.id;
      total += hit;
      in += hit && x >= 0 && x < kWidth && y >= 0 && y < kHeight;
    }
  ASSERT_GT(in, 100u);
  ASSERT_LT(in, total * 9 / 10);
  EXPECT_NEAR(visible_fraction(env_of(far), far.id, shot_camera(side), fs_).fraction(),
              double(in) / total, 0.03);
}

// ---- bad input, atomicity, determinism -------------------------------------------------------

std::vector<std::string> outputs_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("frame.", 0) == 0 || n == "cameras.json" || n == "classes.json") continue;
    out.push_back(n);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(writers_bad_input, missing_frames_are_named_and_nothing_is_written) {
  const fs::path root = fresh_dir("missing");
  const fs::path dir = root / "render" / "main";
  write_shot(dir, forest(), path(5));
  fs::remove(dir / "frame.0002.exr");
  fs::remove(dir / "frame.0004.png");
  const fs::path log = root / "log.txt";
  const std::string args = "--recipe " + (root / "render" / "recipe.yaml").string() + " --plants " +
                           (root / "render" / "plants.csv").string() + " -o " + dir.string();
  EXPECT_EQ(run_dataset(args, log), 3);
  const std::string text = read_text(log);
  EXPECT_NE(text.find("frame(s) 2,4 are missing"), std::string::npos) << text;
  EXPECT_NE(text.find("nothing was written"), std::string::npos) << text;
  EXPECT_TRUE(outputs_in(dir).empty()) << "left: " << outputs_in(dir).size() << " entries";
  // a record that does not describe its EXR (another run's frame) is refused the same way
  write_shot(dir, forest(), path(5));
  json cams = read_json(dir / "cameras.json");
  cams["frames"][2]["fingerprint"] = "another-run";
  std::ofstream(dir / "cameras.json") << cams.dump();
  EXPECT_EQ(run_dataset(args, log), 3);
  EXPECT_NE(read_text(log).find("frame(s) 3 do not match"), std::string::npos) << read_text(log);
  EXPECT_TRUE(outputs_in(dir).empty());
  // the frames that are there can be written by naming them
  EXPECT_EQ(run_dataset(args + " --frames 1-2,4-5", log), 0) << read_text(log);
  EXPECT_TRUE(fs::exists(dir / "coco.json"));
}

TEST(writers_bad_input, unknown_format_names_and_previewless_colmap_are_exit_2_at_their_key) {
  const fs::path root = fresh_dir("names");
  const fs::path dir = root / "render" / "main";
  write_shot(dir, forest(), path(2), "file", "  formats: [colmap, cocoo]\n");
  const fs::path log = root / "log.txt";
  const std::string args = "--recipe " + (root / "render" / "recipe.yaml").string() + " --plants " +
                           (root / "render" / "plants.csv").string() + " -o " + dir.string();
  EXPECT_EQ(run_dataset(args, log), 2);
  std::string text = read_text(log);
  EXPECT_NE(text.find("recipe.yaml:11:"), std::string::npos) << text;
  EXPECT_NE(text.find("unknown format 'cocoo'"), std::string::npos) << text;
  EXPECT_NE(text.find("(did you mean 'coco'?)"), std::string::npos) << text;
  EXPECT_EQ(run_dataset(args + " --set 'dataset.formats=[masks, masks]'", log), 2);
  EXPECT_NE(read_text(log).find("listed twice"), std::string::npos) << read_text(log);
  EXPECT_EQ(run_dataset(args + " --set 'dataset.formats=[nerf]' --set render.preview=false", log),
            2);
  text = read_text(log);
  EXPECT_NE(text.find("--set render.preview=false"), std::string::npos) << text;
  EXPECT_NE(text.find("set render.preview: true"), std::string::npos) << text;
  EXPECT_EQ(run_dataset(args + " --set dataset.depth_format=png8", log), 2);
  EXPECT_NE(read_text(log).find("png16, exr"), std::string::npos) << read_text(log);
  EXPECT_TRUE(outputs_in(dir).empty());
  // a plant list that lacks a tree of the shot
  std::ofstream(root / "render" / "plants.csv")
      << "# sylva plants.csv "
         "1\nid,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
         "crown_radius,crown_bottom,crown_top,trunk_radius\n5,oak,-2.5,0,9,10,1,3,0,1,0,0.5,6.5,1."
         "6,2.2,6.5,0.35\n";
  EXPECT_EQ(run_dataset(args + " --set 'dataset.formats=[coco]'", log), 2);
  EXPECT_NE(read_text(log).find("which this plant list does not have"), std::string::npos)
      << read_text(log);
  EXPECT_TRUE(outputs_in(dir).empty());
}

TEST(writers_determinism,
     outputs_are_byte_identical_for_one_and_two_threads_and_reruns_replace_them) {
  const Shot a =
      make_shot("det1", forest(), path(5), "file", "  points_per_frame: 500\n", "--threads 1");
  const Shot b =
      make_shot("det2", forest(), path(5), "file", "  points_per_frame: 500\n", "--threads 2");
  ASSERT_EQ(a.rc, 0) << a.log;
  ASSERT_EQ(b.rc, 0) << b.log;
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a.dir)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a.dir);
    ASSERT_TRUE(fs::is_regular_file(b.dir / rel)) << rel;
    ASSERT_EQ(read_text(e.path()), read_text(b.dir / rel))
        << rel << " differs between --threads 1 and 2";
    ++files;
  }
  EXPECT_GT(files, 40u);
  // a rerun swaps whole folders in: no temporary is left, a file of the old run does not
  // survive, and a staged folder of a killed run (its process gone) is removed
  std::ofstream(a.dir / "masks" / "stale.txt") << "old";
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  const fs::path abandoned = a.dir / ("colmap.tmp-" + std::to_string(dead) + "-0");
  fs::create_directories(abandoned / "sparse" / "0");
  const fs::path live = a.dir / ("colmap.tmp-" + std::to_string(::getpid()) + "-7");
  fs::create_directories(live);
  EXPECT_EQ(
      run_dataset("--recipe " + (a.dir.parent_path() / "recipe.yaml").string() + " --plants " +
                      (a.dir.parent_path() / "plants.csv").string() + " -o " + a.dir.string(),
                  a.root / "log2.txt"),
      0);
  EXPECT_FALSE(fs::exists(a.dir / "masks" / "stale.txt"));
  EXPECT_FALSE(fs::exists(abandoned));
  EXPECT_TRUE(fs::exists(live)) << "a running process's staged folder is left alone";
  fs::remove_all(live);
  for (const auto& e : fs::directory_iterator(a.dir))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

}  // namespace

namespace {

TEST(writers_options, depth_format_exr_and_the_track_window_are_honoured) {
  const Shot shot = make_shot("options", forest(), path(5), "file",
                              "  formats: [colmap, nerf]\n  depth_format: exr\n  track_window: 1\n"
                              "  points_per_frame: 200\n");
  ASSERT_EQ(shot.rc, 0) << shot.log;
  const json t = read_json(shot.dir / "transforms.json");
  EXPECT_FALSE(t.contains("depth_unit_scale_factor")) << "metres in EXR";
  const Scene s = forest();
  const std::vector<Camera> cams = path(5);
  for (int i = 0; i < 5; ++i) {
    const std::string rel = t["frames"][i]["depth_file_path"];
    EXPECT_EQ(rel, "depth/" + frame_name("depth", i + 1, ".exr"));
    int w, h;
    const std::vector<float> z = read_exr_channel(shot.dir / rel, "Z", w, h);
    ASSERT_EQ(z.size(), size_t(kWidth) * kHeight);
    for (int y = 0; y < kHeight; y += 9)
      for (int x = 0; x < kWidth; x += 11) {
        const double want = cast(s, cams[i], x + 0.5, y + 0.5).depth;
        if (std::isfinite(want))
          ASSERT_EQ(z[size_t(y) * kWidth + x], float(want));
        else
          ASSERT_TRUE(std::isinf(z[size_t(y) * kWidth + x]));
      }
  }
  const Model m = read_text_model(shot.dir / "colmap" / "sparse" / "0");
  size_t longest = 0;
  for (const auto& [pid, p] : m.pts) {
    const uint32_t own = p.track.front().first;  // the frame it was sampled in comes first
    for (const auto& [im, idx] : p.track)
      EXPECT_LE(std::abs(int(im) - int(own)), 1) << "track_window 1: point " << pid;
    longest = std::max(longest, p.track.size());
  }
  EXPECT_EQ(longest, 3u) << "its frame and both neighbours";
}

}  // namespace

namespace {

TEST(writers_bad_input, more_trees_than_16_bit_masks_can_name_is_a_limit_error) {
  // every pixel its own tree: 4 frames of 160x120 = 76800 distinct plants > 65535
  const fs::path root = fresh_dir("many_trees");
  const fs::path dir = root / "render" / "main";
  Scene s;
  s.ground = false;
  write_shot(dir, s, path(4), "file", "  formats: [masks]\n",
             [](int frame, std::vector<uint32_t>& inst) {
               for (size_t p = 0; p < inst.size(); ++p)
                 inst[p] = uint32_t((frame - 1) * inst.size() + p);
             });
  std::ofstream csv(root / "render" / "plants.csv");
  csv << "# sylva plants.csv "
         "1\nid,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
         "crown_radius,crown_bottom,crown_top,trunk_radius\n";
  for (int id = 0; id < 4 * kWidth * kHeight; ++id)
    csv << id << ",oak,1,0,1,10,1,3,0,1,0,0.5,6,1,2,6,0.3\n";
  csv.close();
  const fs::path log = root / "log.txt";
  const std::string args = "--recipe " + (root / "render" / "recipe.yaml").string() + " --plants " +
                           (root / "render" / "plants.csv").string() + " -o " + dir.string();
  EXPECT_EQ(run_dataset(args, log), 4);
  const std::string text = read_text(log);
  EXPECT_NE(text.find("76800 distinct trees"), std::string::npos) << text;
  EXPECT_NE(text.find("kMaxMaskTrees"), std::string::npos) << text;
  EXPECT_TRUE(outputs_in(dir).empty());
  // three frames fit (57600 trees)
  EXPECT_EQ(run_dataset(args + " --frames 1-3", log), 0) << read_text(log);
  int w, h, ch;
  const auto v = read_png_values(dir / "masks" / "instance.0003.png", w, h, ch);
  EXPECT_EQ(v.back(), 3u * kWidth * kHeight) << "the last tree's value";
}

}  // namespace

// A format dropped from dataset.formats leaves the shot folder: no model of an older shot
// beside the current files.
TEST(writers_options, formats_left_out_of_a_rerun_are_removed) {
  const Shot shot = make_shot("dropped", forest(), path(3), "file", "  points_per_frame: 100\n");
  ASSERT_EQ(shot.rc, 0) << shot.log;
  for (const char* f : {"colmap", "transforms.json", "depth", "masks", "coco.json", "flow"})
    ASSERT_TRUE(fs::exists(shot.dir / f)) << f;
  const std::string coco = read_text(shot.dir / "coco.json");
  const fs::path log = shot.root / "rerun.txt";
  ASSERT_EQ(run_dataset("--recipe " + (shot.dir.parent_path() / "recipe.yaml").string() + " --plants " +
                            (shot.dir.parent_path() / "plants.csv").string() + " -o " + shot.dir.string() +
                            " --set 'dataset.formats=[coco]'",
                        log),
            0)
      << read_text(log);
  for (const char* f : {"colmap", "transforms.json", "depth", "masks", "flow"})
    EXPECT_FALSE(fs::exists(shot.dir / f)) << f << "\n" << read_text(log);
  EXPECT_EQ(read_text(shot.dir / "coco.json"), coco);
  EXPECT_TRUE(fs::exists(shot.dir / "frame.0001.exr"));  // the frames stay
}
