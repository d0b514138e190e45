// sylva-dataset's run(): check the shot, process its frames in parallel blocks, assemble the
// per-frame results in frame order, write every format into staged folders, swap them in.
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <signal.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <glm/mat3x3.hpp>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/frames.h"
#include "pipeline/core/log.h"
#include "pipeline/core/rng.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/formats/plants_csv.h"
#include "pipeline/recipe/recipe.h"
#include "stages/dataset/outputs.h"
#include "stages/dataset/writers.h"
#include "sylva/version.h"

namespace sylva::dataset_writers {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using detail::StagedFolder;

namespace {

// ---- what the run does ------------------------------------------------------------------

struct Plan {
  bool colmap = false, nerf = false, masks = false, coco = false, flow = false;
  bool flow_skipped = false;  // random cameras: consecutive frames are unrelated
  DatasetParams p;
  bool needs_preview() const { return colmap; }
  bool needs_plants() const { return masks || coco; }
};

// One COLMAP point3D sampled from a frame, with the frames that see it.
struct Observation {
  int pos = 0;  // position of the frame in the shot's list
  double u = 0, v = 0;
};
struct SampledPoint {
  glm::dvec3 xyz{0.0};
  std::array<uint8_t, 3> rgb{};
  std::vector<Observation> track;  // its own frame first, then the others in list order
};
struct Annotation {
  TreeMask mask;
  double distance = 0;
  double visible = 0;
};
struct FrameResult {
  std::vector<SampledPoint> points;
  std::vector<Annotation> trees;  // ascending plant id
};

// ---- shot checks --------------------------------------------------------------------------

std::string exr_fingerprint(const fs::path& file) {
  try {
    Imf::InputFile in(file.c_str());
    const auto* a = in.header().findTypedAttribute<Imf::StringAttribute>("sylva:fingerprint");
    return a ? a->value() : "";
  } catch (const std::exception&) {
    return "?";  // unreadable
  }
}

// Every frame's EXR (current: its fingerprint is the record's), preview and camera record,
// or an IoError naming what is missing, before anything is written.
std::vector<ShotCamera> check_shot(const fs::path& shot, const std::vector<int>& frames,
                                   const Plan& plan) {
  const fs::path cameras_file = shot / dataset::kCamerasName;
  std::error_code ec;
  if (!fs::is_regular_file(cameras_file, ec))
    throw IoError(cameras_file.string() +
                  " is missing: render the shot first (sylva run, or "
                  "sylva-render -o " +
                  shot.string() + ")");
  std::map<int, ShotCamera> by_frame;
  for (ShotCamera& c : read_cameras_json(cameras_file)) by_frame[c.frame] = std::move(c);
  std::vector<int> missing, stale;
  std::vector<ShotCamera> out;
  for (int f : frames) {
    const fs::path exr = shot / dataset::frame_exr_name(f);
    const bool have_exr = fs::is_regular_file(exr, ec);
    const bool have_png = !plan.needs_preview() && !plan.nerf
                              ? true
                              : fs::is_regular_file(shot / dataset::frame_preview_name(f), ec);
    auto it = by_frame.find(f);
    if (!have_exr || !have_png || it == by_frame.end()) {
      missing.push_back(f);
      continue;
    }
    const std::string fp = exr_fingerprint(exr);
    if (fp == "?" || fp != it->second.fingerprint) {
      stale.push_back(f);
      continue;
    }
    out.push_back(it->second);
  }
  if (!missing.empty() || !stale.empty()) {
    std::string msg = shot.string() + ":";
    if (!missing.empty())
      msg += " frame(s) " + format_frames(missing) + " are missing (an EXR" +
             std::string(plan.needs_preview() || plan.nerf ? ", its preview PNG" : "") +
             " or its cameras.json record; a partly rendered farm shot?)";
    if (!stale.empty())
      msg += std::string(missing.empty() ? "" : ";") + " frame(s) " + format_frames(stale) +
             " do not match their cameras.json records (unreadable, or rendered by another run)";
    msg += ": render them (sylva run, or sylva-render --frames " + format_frames([&] {
             std::vector<int> all = missing;
             all.insert(all.end(), stale.begin(), stale.end());
             std::sort(all.begin(), all.end());
             return all;
           }()) +
           "); nothing was written";
    throw IoError(msg);
  }
  return out;
}

// Staged folders ("<folder>.tmp-<pid>-<n>") that a killed run left behind: removed when
// their process is gone.
void remove_abandoned_temporaries(const fs::path& shot) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(shot, ec)) {
    const std::string name = e.path().filename().string();
    const size_t at = name.find(dataset::kWriterTempInfix);
    if (at == std::string::npos || !e.is_directory(ec)) continue;
    const std::string folder = name.substr(0, at);
    if (folder != dataset::kColmapDir && folder != dataset::kDepthDir &&
        folder != dataset::kMasksDir && folder != dataset::kFlowDir)
      continue;
    const std::string rest = name.substr(at + std::strlen(dataset::kWriterTempInfix));
    const auto pid = parse_int(rest.substr(0, rest.find('-')));
    if (!pid || *pid <= 0 || (::kill(static_cast<pid_t>(*pid), 0) != 0 && errno == ESRCH)) {
      fs::remove_all(e.path(), ec);
      if (!ec) log::info("removed ", e.path().string(), ", left by an interrupted run");
    }
  }
}

// ---- per-frame work -------------------------------------------------------------------------

bool depth_agrees(double expected, double found, const DatasetParams& p) {
  return std::isfinite(found) && std::abs(found - expected) <=
                                     std::max(p.depth_tolerance_min, p.depth_tolerance * expected);
}

// Whether frame `f` sees, at pixel coordinates (u, v) (inside the frame), a surface at planar
// depth `z`: the depth of the pixel holding (u, v) agrees, and so does the bilinear
// interpolation of inverse depth over the four pixel centres around it (exact on planes,
// however slanted; a mix of two surfaces at an occlusion edge, or of sky, disagrees).
bool sees(const FrameData& f, double u, double v, double z, const DatasetParams& p) {
  if (!depth_agrees(z, f.z[f.at(static_cast<int>(u), static_cast<int>(v))], p)) return false;
  const double gx = std::clamp(u - 0.5, 0.0, f.width - 1.0),
               gy = std::clamp(v - 0.5, 0.0, f.height - 1.0);
  const int x0 = std::min(static_cast<int>(gx), f.width - 1),
            y0 = std::min(static_cast<int>(gy), f.height - 1);
  const int x1 = std::min(x0 + 1, f.width - 1), y1 = std::min(y0 + 1, f.height - 1);
  const double ax = gx - x0, ay = gy - y0;
  auto inv = [&](int x, int y) { return 1.0 / static_cast<double>(f.z[f.at(x, y)]); };  // 0 on sky
  const double iz = (1 - ay) * ((1 - ax) * inv(x0, y0) + ax * inv(x1, y0)) +
                    ay * ((1 - ax) * inv(x0, y1) + ax * inv(x1, y1));
  return iz > 0 && depth_agrees(z, 1.0 / iz, p);
}

// Points sampled on a stratified grid: nx × ny <= points_per_frame cells, one pixel per cell
// chosen by a hash of (frame, cell); sky pixels give no point.
std::vector<SampledPoint> sample_points(int pos, const std::vector<ShotCamera>& cams,
                                        const std::vector<std::shared_ptr<FrameData>>& cache,
                                        const DatasetParams& p) {
  const FrameData& f = *cache[pos];
  const ShotCamera& cam = cams[pos];
  std::vector<SampledPoint> out;
  const int n = p.points_per_frame;
  if (n <= 0) return out;
  const int nx =
      std::clamp(static_cast<int>(std::lround(std::sqrt(double(n) * f.width / f.height))), 1,
                 std::min(n, f.width));
  const int ny = std::clamp(n / nx, 1, f.height);
  const RandomStream rng(0x5eed'd47a'5e7ULL, {static_cast<uint64_t>(cam.frame)});
  const int lo = std::max(0, pos - p.track_window);
  const int hi = std::min(static_cast<int>(cams.size()) - 1, pos + p.track_window);
  for (int cy = 0; cy < ny; ++cy) {
    for (int cx = 0; cx < nx; ++cx) {
      const int x0 = cx * f.width / nx, x1 = (cx + 1) * f.width / nx;
      const int y0 = cy * f.height / ny, y1 = (cy + 1) * f.height / ny;
      if (x1 <= x0 || y1 <= y0) continue;
      const uint64_t r = rng.at(static_cast<uint64_t>(cy) * nx + cx);
      const int x = x0 + static_cast<int>((r & 0xffffffffu) % static_cast<uint64_t>(x1 - x0));
      const int y = y0 + static_cast<int>((r >> 32) % static_cast<uint64_t>(y1 - y0));
      const size_t px = f.at(x, y);
      const double z = f.z[px];
      if (!std::isfinite(z) || !(z > 0)) continue;
      SampledPoint sp;
      sp.xyz = cam.unproject(x + 0.5, y + 0.5, z);
      if (!f.rgb.empty()) sp.rgb = {f.rgb[3 * px], f.rgb[3 * px + 1], f.rgb[3 * px + 2]};
      sp.track.push_back({pos, x + 0.5, y + 0.5});
      // the other frames of the window that see it: in front, inside, depth agreeing
      for (int g = lo; g <= hi; ++g) {
        if (g == pos) continue;
        const ShotCamera& cg = cams[g];
        const FrameData& fg = *cache[g];
        const glm::dvec3 c = cg.to_camera(sp.xyz);
        if (!(c.z > 1e-6)) continue;
        const double u = cg.fx * c.x / c.z + cg.cx, v = cg.fy * c.y / c.z + cg.cy;
        if (!(u >= 0 && u < fg.width && v >= 0 && v < fg.height)) continue;
        if (!sees(fg, u, v, c.z, p)) continue;
        sp.track.push_back({g, u, v});
      }
      out.push_back(std::move(sp));
    }
  }
  return out;
}

std::vector<Annotation> annotate(const FrameData& f, const ShotCamera& cam,
                                 const std::map<uint32_t, const PlantRow*>& plants,
                                 const fs::path& plants_file, bool visibility) {
  std::vector<Annotation> out;
  for (TreeMask& m : tree_masks(f.instance, f.width, f.height)) {
    auto it = plants.find(m.plant_id);
    if (it == plants.end())
      throw InputError(SourceLoc{plants_file.string()},
                       "frame " + std::to_string(f.frame) + " shows plant " +
                           std::to_string(m.plant_id) +
                           ", which this plant list does not have: give the plants.csv the "
                           "shot was rendered from (--plants <dataset>/ecosystem/plants.csv)");
    const PlantRow& row = *it->second;
    Annotation a;
    const glm::dvec3 base(row.x, row.y, row.z);
    a.distance = glm::length(cam.centre() - base);
    if (visibility) {
      Envelope env{base, row.trunk_radius, row.crown_radius, row.crown_bottom, row.crown_top};
      a.visible = visible_fraction(env, m.plant_id, cam, f).fraction();
    }
    a.mask = std::move(m);
    out.push_back(std::move(a));
  }
  return out;
}

void write_depth(const FrameData& f, const fs::path& dir, const Plan& plan) {
  if (plan.p.depth_format == "exr") {
    detail::write_exr(dir / fs::path(dataset::depth_exr_name(f.frame)).filename(), f.width,
                      f.height, {{"Z", f.z.data()}},
                      "planar depth in metres along the optical axis; +inf on sky");
    return;
  }
  std::vector<uint16_t> mm(f.z.size());
  for (size_t i = 0; i < f.z.size(); ++i) {
    const double z = f.z[i];
    // 0 = no depth: sky, or beyond 65.535 m (depth_format exr keeps every depth)
    if (!std::isfinite(z) || !(z > 0) || z * 1000 > 65535.0) {
      mm[i] = 0;
      continue;
    }
    mm[i] = static_cast<uint16_t>(std::clamp(std::lround(z * 1000), 1L, 65535L));
  }
  detail::write_png(dir / fs::path(dataset::depth_png_name(f.frame)).filename(), f.width, f.height,
                    1, 16, mm.data());
}

void write_semantic(const FrameData& f, const fs::path& dir) {
  std::vector<uint8_t> c(f.cls.size());
  for (size_t i = 0; i < c.size(); ++i)
    c[i] = static_cast<uint8_t>(std::min<uint32_t>(f.cls[i], 255));
  detail::write_png(dir / fs::path(dataset::semantic_mask_name(f.frame)).filename(), f.width,
                    f.height, 1, 8, c.data());
}

void write_flow(const FlowImage& fl, int frame, const fs::path& dir) {
  // flow.valid as half: 0 and 1 are exact (0x0000, 0x3c00)
  std::vector<uint16_t> valid(fl.valid.size());
  for (size_t i = 0; i < valid.size(); ++i) valid[i] = fl.valid[i] ? 0x3c00 : 0;
  detail::write_exr(
      dir / fs::path(dataset::flow_name(frame)).filename(), fl.width, fl.height,
      {{"flow.u", fl.u.data()}, {"flow.v", fl.v.data()}, {"flow.valid", valid.data(), true}},
      "forward flow to the next frame of the shot in pixels (u right, v down); "
      "flow.valid (half) 0 on sky, where the point leaves the next frame or is occluded there",
      detail::ExrCodec::kRle);
}

void link_or_copy(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_hard_link(from, to, ec);
  if (!ec) return;
  fs::copy_file(from, to, fs::copy_options::overwrite_existing, ec);
  if (ec)
    throw IoError("cannot link or copy " + from.string() + " to " + to.string() + ": " +
                  ec.message());
}

// ---- COLMAP ---------------------------------------------------------------------------------

struct Intrinsics {
  int width, height;
  double fx, fy, cx, cy;
  auto key() const { return std::tuple(width, height, fx, fy, cx, cy); }
};

struct ColmapModel {
  std::vector<Intrinsics> cameras;     // camera id = index + 1
  std::vector<uint32_t> image_camera;  // per position
  struct Point2D {
    double x, y;
    uint64_t point3d;
  };
  std::vector<std::vector<Point2D>> points2d;  // per position (image id = position + 1)
  struct Track {
    uint32_t image;
    uint32_t index;
  };
  struct Point3D {
    glm::dvec3 xyz;
    std::array<uint8_t, 3> rgb;
    std::vector<Track> track;
  };
  std::vector<Point3D> points3d;  // point id = index + 1
};

ColmapModel build_colmap(const std::vector<ShotCamera>& cams,
                         const std::vector<FrameResult>& results) {
  ColmapModel m;
  std::map<std::tuple<int, int, double, double, double, double>, uint32_t> ids;
  for (const ShotCamera& c : cams) {
    Intrinsics in{c.width, c.height, c.fx, c.fy, c.cx, c.cy};
    auto [it, added] = ids.try_emplace(in.key(), static_cast<uint32_t>(m.cameras.size() + 1));
    if (added) m.cameras.push_back(in);
    m.image_camera.push_back(it->second);
  }
  m.points2d.resize(cams.size());
  for (const FrameResult& r : results)
    for (const SampledPoint& sp : r.points) {
      const uint64_t id = m.points3d.size() + 1;
      ColmapModel::Point3D p{sp.xyz, sp.rgb, {}};
      for (const Observation& o : sp.track) {
        auto& list = m.points2d[o.pos];
        p.track.push_back({static_cast<uint32_t>(o.pos + 1), static_cast<uint32_t>(list.size())});
        list.push_back({o.u, o.v, id});
      }
      m.points3d.push_back(std::move(p));
    }
  return m;
}

void write_colmap(const ColmapModel& m, const std::vector<ShotCamera>& cams,
                  const fs::path& sparse) {
  auto num = [](double v) { return format_double(v); };
  // ---- text
  std::string cam_txt =
      "# Camera list with one line of data per camera:\n"
      "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      "# Number of cameras: " +
      std::to_string(m.cameras.size()) + "\n";
  for (size_t i = 0; i < m.cameras.size(); ++i) {
    const Intrinsics& c = m.cameras[i];
    cam_txt += std::to_string(i + 1) + " PINHOLE " + std::to_string(c.width) + " " +
               std::to_string(c.height) + " " + num(c.fx) + " " + num(c.fy) + " " + num(c.cx) +
               " " + num(c.cy) + "\n";
  }
  size_t observations = 0;
  for (const auto& l : m.points2d) observations += l.size();
  std::string img_txt =
      "# Image list with two lines of data per image:\n"
      "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      "# Number of images: " +
      std::to_string(cams.size()) + ", mean observations per image: " +
      num(cams.empty() ? 0.0 : double(observations) / double(cams.size())) + "\n";
  struct Pose {
    std::array<double, 4> q;
    glm::dvec3 t;
  };
  std::vector<Pose> poses;
  for (const ShotCamera& c : cams) {
    const glm::dmat3 r(c.cv_from_world);
    poses.push_back({quaternion_of(r), glm::dvec3(c.cv_from_world[3])});
  }
  for (size_t i = 0; i < cams.size(); ++i) {
    const Pose& p = poses[i];
    img_txt += std::to_string(i + 1) + " " + num(p.q[0]) + " " + num(p.q[1]) + " " + num(p.q[2]) +
               " " + num(p.q[3]) + " " + num(p.t.x) + " " + num(p.t.y) + " " + num(p.t.z) + " " +
               std::to_string(m.image_camera[i]) + " " + dataset::colmap_image_name(cams[i].frame) +
               "\n";
    std::string line;
    for (const auto& pt : m.points2d[i]) {
      if (!line.empty()) line += ' ';
      line += num(pt.x) + " " + num(pt.y) + " " + std::to_string(pt.point3d);
    }
    img_txt += line + "\n";
  }
  size_t track_sum = 0;
  for (const auto& p : m.points3d) track_sum += p.track.size();
  std::string pts_txt =
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      "# Number of points: " +
      std::to_string(m.points3d.size()) + ", mean track length: " +
      num(m.points3d.empty() ? 0.0 : double(track_sum) / double(m.points3d.size())) + "\n";
  for (size_t i = 0; i < m.points3d.size(); ++i) {
    const auto& p = m.points3d[i];
    pts_txt += std::to_string(i + 1) + " " + num(p.xyz.x) + " " + num(p.xyz.y) + " " +
               num(p.xyz.z) + " " + std::to_string(p.rgb[0]) + " " + std::to_string(p.rgb[1]) +
               " " + std::to_string(p.rgb[2]) + " 0";
    for (const auto& t : p.track)
      pts_txt += " " + std::to_string(t.image) + " " + std::to_string(t.index);
    pts_txt += "\n";
  }
  write_file_atomic(sparse / dataset::kColmapCamerasText, cam_txt);
  write_file_atomic(sparse / dataset::kColmapImagesText, img_txt);
  write_file_atomic(sparse / dataset::kColmapPointsText, pts_txt);
  // ---- binary (COLMAP 3.8 reconstruction.cc: little-endian; camera_t, image_t, point2D_t
  //      uint32, point3D_t uint64, model id int32; PINHOLE = 1; -1 ids as 2^64 - 1)
  bin::Writer cb;
  cb.u64(m.cameras.size());
  for (size_t i = 0; i < m.cameras.size(); ++i) {
    const Intrinsics& c = m.cameras[i];
    cb.u32(static_cast<uint32_t>(i + 1));
    cb.u32(1);  // int32 model id: PINHOLE
    cb.u64(static_cast<uint64_t>(c.width));
    cb.u64(static_cast<uint64_t>(c.height));
    for (double v : {c.fx, c.fy, c.cx, c.cy}) cb.f64(v);
  }
  bin::Writer ib;
  ib.u64(cams.size());
  for (size_t i = 0; i < cams.size(); ++i) {
    const Pose& p = poses[i];
    ib.u32(static_cast<uint32_t>(i + 1));
    for (double v : p.q) ib.f64(v);
    for (double v : {p.t.x, p.t.y, p.t.z}) ib.f64(v);
    ib.u32(m.image_camera[i]);
    const std::string name = dataset::colmap_image_name(cams[i].frame);
    ib.raw(name.data(), name.size());
    ib.u8(0);
    ib.u64(m.points2d[i].size());
    for (const auto& pt : m.points2d[i]) {
      ib.f64(pt.x);
      ib.f64(pt.y);
      ib.u64(pt.point3d);
    }
  }
  bin::Writer pb;
  pb.u64(m.points3d.size());
  for (size_t i = 0; i < m.points3d.size(); ++i) {
    const auto& p = m.points3d[i];
    pb.u64(i + 1);
    for (double v : {p.xyz.x, p.xyz.y, p.xyz.z}) pb.f64(v);
    for (uint8_t c : p.rgb) pb.u8(c);
    pb.f64(0.0);
    pb.u64(p.track.size());
    for (const auto& t : p.track) {
      pb.u32(t.image);
      pb.u32(t.index);
    }
  }
  write_file_atomic(sparse / dataset::kColmapCamerasBinary, cb.data());
  write_file_atomic(sparse / dataset::kColmapImagesBinary, ib.data());
  write_file_atomic(sparse / dataset::kColmapPointsBinary, pb.data());
}

// ---- JSON documents --------------------------------------------------------------------------

json matrix_rows(const glm::dmat4& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) {
    json row = json::array();
    for (int c = 0; c < 4; ++c) row.push_back(m[c][r]);
    rows.push_back(row);
  }
  return rows;
}

json transforms_document(const std::vector<ShotCamera>& cams, const Plan& plan) {
  json j;
  bool shared = true;
  for (const ShotCamera& c : cams)
    shared = shared && c.width == cams[0].width && c.height == cams[0].height &&
             c.fx == cams[0].fx && c.fy == cams[0].fy && c.cx == cams[0].cx && c.cy == cams[0].cy;
  auto intrinsics = [](json& o, const ShotCamera& c) {
    o["camera_model"] = "OPENCV";
    o["fl_x"] = c.fx, o["fl_y"] = c.fy, o["cx"] = c.cx, o["cy"] = c.cy;
    o["w"] = c.width, o["h"] = c.height;
    o["k1"] = 0.0, o["k2"] = 0.0, o["p1"] = 0.0, o["p2"] = 0.0;
  };
  if (shared && !cams.empty()) intrinsics(j, cams[0]);
  if (plan.p.depth_format == "png16") j["depth_unit_scale_factor"] = 0.001;
  json frames = json::array();
  for (size_t i = 0; i < cams.size(); ++i) {
    const ShotCamera& c = cams[i];
    json f;
    if (!shared) intrinsics(f, c);
    f["file_path"] = dataset::frame_preview_name(c.frame);
    f["transform_matrix"] = matrix_rows(c.world_from_gl);
    f["depth_file_path"] = plan.p.depth_format == "exr" ? dataset::depth_exr_name(c.frame)
                                                        : dataset::depth_png_name(c.frame);
    f["colmap_im_id"] = i + 1;
    frames.push_back(f);
  }
  j["frames"] = frames;
  return j;
}

// The files of formats this run does not write (dropped from dataset.formats, or flow of a
// shot whose cameras became random): removed once the requested ones are in place, so the
// shot folder never holds a model of an older shot beside the current one.
void remove_unrequested_outputs(const fs::path& shot, const Plan& plan) {
  std::vector<std::string> gone;
  if (!plan.colmap) gone.push_back(dataset::kColmapDir);
  if (!plan.nerf) gone.insert(gone.end(), {dataset::kTransformsName, dataset::kDepthDir});
  if (!plan.masks) gone.push_back(dataset::kMasksDir);
  if (!plan.coco) gone.push_back(dataset::kCocoName);
  if (!plan.flow) gone.push_back(dataset::kFlowDir);
  for (const std::string& name : gone) {
    std::error_code ec;
    if (!fs::exists(shot / name, ec)) continue;
    fs::remove_all(shot / name, ec);
    if (ec) throw IoError("cannot remove " + (shot / name).string() + ": " + ec.message());
    log::info("removed ", (shot / name).string(), " (not in dataset.formats for this shot)");
  }
}

}  // namespace

// ---- run ----------------------------------------------------------------------------------------

RunStats run(const RunOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  RunStats stats;
  if (opt.out.empty())
    throw InputError(SourceLoc{"-o", 0, 0}, "-o/--out: give the shot folder (render/<shot>)");
  const LoadedRecipe lr =
      opt.recipe.empty() ? default_recipe("adhoc", opt.sets) : load_recipe(opt.recipe, opt.sets);
  {
    DiagnosticSink sink;
    check_dataset(lr, sink);
    sink.throw_if_any();
  }
  Plan plan;
  plan.p = lr.recipe.dataset;
  for (const std::string& f : plan.p.formats) {
    plan.colmap |= f == "colmap", plan.nerf |= f == "nerf", plan.masks |= f == "masks";
    plan.coco |= f == "coco", plan.flow |= f == "flow";
  }
  if (plan.flow && lr.recipe.render.camera.mode == "random") {
    plan.flow = false, plan.flow_skipped = true;
  }
  const bool given = !opt.frames.empty();
  std::vector<int> frames = parse_frames(given ? opt.frames : lr.recipe.render.frames,
                                         given ? "--frames" : "render.frames");
  std::sort(frames.begin(), frames.end());
  const fs::path shot(opt.out);
  const std::vector<ShotCamera> cams = check_shot(shot, frames, plan);
  const int n = static_cast<int>(cams.size());
  if (plan.flow_skipped)
    log::info("flow: skipped (render.camera.mode random: consecutive frames are unrelated views)");
  remove_abandoned_temporaries(shot);
  if (!plan.colmap && !plan.nerf && !plan.masks && !plan.coco && !plan.flow) {
    log::info("dataset: no format to write (dataset.formats)");
    return stats;
  }

  std::vector<PlantRow> plant_rows;
  std::map<uint32_t, const PlantRow*> plants;
  std::vector<std::string> species;
  if (plan.needs_plants()) {
    if (opt.plants.empty())
      throw InputError(
          SourceLoc{"--plants", 0, 0},
          "--plants: give the shot's ecosystem/plants.csv (masks and coco name the trees)");
    plant_rows = read_plants_csv(opt.plants);
    std::set<std::string> names;
    for (const PlantRow& r : plant_rows) plants[r.id] = &r, names.insert(r.species);
    species.assign(names.begin(), names.end());
  }
  std::vector<std::string> class_names;  // COCO's categories
  if (plan.coco) {
    try {
      const nlohmann::json cj = nlohmann::json::parse(read_file(shot / dataset::kClassesName));
      for (const auto& c : cj.at("classes")) {
        const size_t id = c.at("id").get<size_t>();
        if (id >= 256) throw std::runtime_error("class id beyond 255");
        if (class_names.size() <= id) class_names.resize(id + 1);
        class_names[id] = c.at("name").get<std::string>();
      }
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw InputError(SourceLoc{(shot / dataset::kClassesName).string()},
                       std::string("not a classes.json of sylva-render: ") + e.what());
    }
  }

  // ---- staged folders
  std::optional<StagedFolder> colmap_dir, depth_dir, masks_dir, flow_dir;
  fs::path sparse, images;
  if (plan.colmap) {
    colmap_dir.emplace(shot, dataset::kColmapDir);
    sparse = colmap_dir->path() / dataset::kColmapSparseDir;
    images = colmap_dir->path() / dataset::kColmapImagesDir;
    fs::create_directories(sparse);
    fs::create_directories(images);
  }
  if (plan.nerf) depth_dir.emplace(shot, dataset::kDepthDir);
  if (plan.masks) masks_dir.emplace(shot, dataset::kMasksDir);
  if (plan.flow) flow_dir.emplace(shot, dataset::kFlowDir);

  // ---- frames in blocks; the cache holds the frames a block's tracks and flow look at
  const int window = std::max(plan.colmap ? plan.p.track_window : 0, plan.flow ? 1 : 0);
  const int block = 8;
  std::vector<std::shared_ptr<FrameData>> cache(static_cast<size_t>(n));
  std::vector<FrameResult> results(static_cast<size_t>(n));
  std::vector<int> flows(static_cast<size_t>(n), 0);
  const bool need_rgb = plan.colmap;
  for (int b = 0; b < n; b += block) {
    const int e = std::min(n, b + block);
    const int lo = std::max(0, b - window), hi = std::min(n, e + window);
    for (int k = 0; k < lo; ++k) cache[k].reset();
    std::vector<int> load;
    for (int k = lo; k < hi; ++k)
      if (!cache[k]) load.push_back(k);
    tbb::parallel_for(size_t{0}, load.size(), [&](size_t i) {
      const int k = load[i];
      const int f = cams[k].frame;
      auto d = std::make_shared<FrameData>(
          read_frame(shot / dataset::frame_exr_name(f),
                     need_rgb ? shot / dataset::frame_preview_name(f) : fs::path(), f));
      if (d->width != cams[k].width || d->height != cams[k].height)
        throw IoError((shot / dataset::frame_exr_name(f)).string() + " is " +
                      std::to_string(d->width) + "x" + std::to_string(d->height) +
                      ", its cameras.json record says " + std::to_string(cams[k].width) + "x" +
                      std::to_string(cams[k].height));
      cache[k] = std::move(d);
    });
    tbb::parallel_for(b, e, [&](int k) {
      const FrameData& f = *cache[k];
      const ShotCamera& cam = cams[k];
      if (plan.nerf) write_depth(f, depth_dir->path(), plan);
      if (plan.masks) write_semantic(f, masks_dir->path());
      if (plan.masks || plan.coco)
        results[k].trees = annotate(f, cam, plants, opt.plants, plan.coco);
      if (plan.colmap) {
        results[k].points = sample_points(k, cams, cache, plan.p);
        link_or_copy(shot / dataset::frame_preview_name(cam.frame),
                     images / dataset::colmap_image_name(cam.frame));
      }
      if (plan.flow && k + 1 < n) {
        write_flow(compute_flow(f, cam, *cache[k + 1], cams[k + 1], plan.p.depth_tolerance,
                                plan.p.depth_tolerance_min),
                   cam.frame, flow_dir->path());
        flows[k] = 1;
      }
    });
    // a processed frame is only looked at again for its depth (tracks and flow of later frames)
    for (int k = b; k < e; ++k) {
      auto slim = std::make_shared<FrameData>();
      slim->frame = cache[k]->frame, slim->width = cache[k]->width, slim->height = cache[k]->height;
      slim->z = std::move(cache[k]->z);
      cache[k] = std::move(slim);
    }
  }
  cache.clear();

  // ---- the shot's trees: instance mask values in ascending plant id
  std::vector<uint32_t> trees;
  {
    std::set<uint32_t> seen;
    for (const FrameResult& r : results)
      for (const Annotation& a : r.trees) seen.insert(a.mask.plant_id);
    trees.assign(seen.begin(), seen.end());
  }
  stats.trees = trees.size();
  auto mask_value = [&](uint32_t id) {
    return static_cast<uint16_t>(std::lower_bound(trees.begin(), trees.end(), id) - trees.begin() +
                                 1);
  };
  if (plan.masks) {
    if (trees.size() > kMaxMaskTrees)
      throw LimitError(
          "the shot shows " + std::to_string(trees.size()) +
          " distinct trees; its 16-bit "
          "instance masks name at most " +
          std::to_string(kMaxMaskTrees) +
          " (kMaxMaskTrees): split the shot (render.frames) or drop masks from dataset.formats");
    tbb::parallel_for(0, n, [&](int k) {
      const ShotCamera& c = cams[k];
      std::vector<uint16_t> img(static_cast<size_t>(c.width) * c.height, 0);
      for (const Annotation& a : results[k].trees) {
        const uint16_t v = mask_value(a.mask.plant_id);
        uint64_t pos = 0;
        for (size_t r = 0; r < a.mask.counts.size(); ++r) {
          const uint64_t len = a.mask.counts[r];
          if (r % 2 == 1)
            for (uint64_t q = pos; q < pos + len; ++q)
              img[static_cast<size_t>(q % c.height) * c.width + static_cast<size_t>(q / c.height)] =
                  v;
          pos += len;
        }
      }
      detail::write_png(
          masks_dir->path() / fs::path(dataset::instance_mask_name(c.frame)).filename(), c.width,
          c.height, 1, 16, img.data());
    });
    json inst;
    inst["generator"] = kGenerator;
    inst["encoding"] =
        "instance.NNNN.png: 16-bit, 0 = no tree, value v = the v-th tree of the shot in "
        "ascending plant id; semantic.NNNN.png: 8-bit class ids of classes.json";
    json list = json::array();
    for (size_t i = 0; i < trees.size(); ++i) {
      const PlantRow& row = *plants.at(trees[i]);
      list.push_back({{"value", i + 1},
                      {"instance_id", trees[i]},
                      {"species", row.species},
                      {"class", "tree"}});
    }
    inst["instances"] = list;
    write_file_atomic(masks_dir->path() / dataset::kInstancesName, inst.dump(2) + "\n");
  }

  // ---- COLMAP model
  if (plan.colmap) {
    const ColmapModel m = build_colmap(cams, results);
    write_colmap(m, cams, sparse);
    stats.points3d = m.points3d.size();
    for (const auto& l : m.points2d) stats.observations += l.size();
  }

  // ---- commit the folders, then the documents that name their files
  for (auto* d : {&colmap_dir, &depth_dir, &masks_dir, &flow_dir})
    if (*d) (*d)->commit();
  if (plan.colmap) {
    for (const char* f : {dataset::kColmapCamerasText, dataset::kColmapImagesText,
                          dataset::kColmapPointsText, dataset::kColmapCamerasBinary,
                          dataset::kColmapImagesBinary, dataset::kColmapPointsBinary})
      stats.written.push_back(dataset::colmap_sparse_name() + "/" + f);
    for (const ShotCamera& c : cams)
      stats.written.push_back(dataset::colmap_images_name() + "/" +
                              dataset::colmap_image_name(c.frame));
  }
  if (plan.nerf) {
    write_file_atomic(shot / dataset::kTransformsName,
                      transforms_document(cams, plan).dump(2) + "\n");
    stats.written.push_back(dataset::kTransformsName);
    for (const ShotCamera& c : cams)
      stats.written.push_back(plan.p.depth_format == "exr" ? dataset::depth_exr_name(c.frame)
                                                           : dataset::depth_png_name(c.frame));
  }
  if (plan.masks) {
    for (const ShotCamera& c : cams) {
      stats.written.push_back(dataset::semantic_mask_name(c.frame));
      stats.written.push_back(dataset::instance_mask_name(c.frame));
    }
    stats.written.push_back(dataset::instances_json_name());
  }
  if (plan.coco) {
    json j;
    j["info"] = {{"description", "Sylva shot " + shot.filename().string()},
                 {"version", "1"},
                 {"generator", std::string(kGenerator)}};
    j["licenses"] = json::array();
    json coco_images = json::array();
    for (const ShotCamera& c : cams)
      coco_images.push_back({{"id", c.frame},
                             {"file_name", dataset::frame_preview_name(c.frame)},
                             {"width", c.width},
                             {"height", c.height}});
    j["images"] = coco_images;
    json cats = json::array();
    for (size_t i = 0; i < class_names.size(); ++i)
      cats.push_back({{"id", i + 1}, {"name", class_names[i]}, {"supercategory", "class"}});
    std::map<std::string, size_t> species_id;
    for (size_t i = 0; i < species.size(); ++i) {
      species_id[species[i]] = class_names.size() + 1 + i;
      cats.push_back(
          {{"id", class_names.size() + 1 + i}, {"name", species[i]}, {"supercategory", "tree"}});
    }
    j["categories"] = cats;
    json anns = json::array();
    size_t next_id = 1;
    for (int k = 0; k < n; ++k) {
      const ShotCamera& c = cams[k];
      for (const Annotation& a : results[k].trees) {
        const PlantRow& row = *plants.at(a.mask.plant_id);
        json ann;
        ann["id"] = next_id++;
        ann["image_id"] = c.frame;
        ann["category_id"] = species_id.at(row.species);
        ann["segmentation"] = {{"counts", a.mask.counts}, {"size", {c.height, c.width}}};
        ann["area"] = a.mask.area;
        ann["bbox"] = {a.mask.x0, a.mask.y0, a.mask.x1 - a.mask.x0 + 1, a.mask.y1 - a.mask.y0 + 1};
        ann["iscrowd"] = 0;
        ann["attributes"] = {{"instance_id", row.id},
                             {"species", row.species},
                             {"age", row.age},
                             {"height", row.height},
                             {"crown_radius", row.crown_radius},
                             {"trunk_radius", row.trunk_radius},
                             {"distance_to_camera", a.distance},
                             {"visible_fraction", a.visible}};
        anns.push_back(std::move(ann));
      }
    }
    stats.annotations = next_id - 1;
    j["annotations"] = std::move(anns);
    write_file_atomic(shot / dataset::kCocoName, j.dump() + "\n");
    stats.written.push_back(dataset::kCocoName);
  }
  for (int k = 0; k < n; ++k)
    if (flows[k]) stats.written.push_back(dataset::flow_name(cams[k].frame)), ++stats.flow_frames;
  remove_unrequested_outputs(shot, plan);
  stats.frames = n;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log::info("dataset: ", n, " frame(s) of ", shot.string(), " in ",
            format_double(std::round(stats.seconds * 1000) / 1000), " s: ", stats.points3d,
            " COLMAP points (", stats.observations, " observations), ", stats.annotations,
            " COCO annotations of ", stats.trees, " trees, ", stats.flow_frames, " flow frame(s)");
  return stats;
}

}  // namespace sylva::dataset_writers
