#include "stages/render/frame_output.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>

#include <Imath/ImathMatrix.h>
#include <Imath/ImathVec.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfVecAttribute.h>
#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "sylva/version.h"

namespace sylva::render {

namespace {

// glm (column-vector, m[col][row]) → Imath row-vector convention (p' = p·M): the same
// memory layout, since M_imath[row][col] = M_glm^T.
Imath::M44f to_imath(const glm::dmat4& m) {
  Imath::M44f r;
  for (int c = 0; c < 4; ++c)
    for (int rr = 0; rr < 4; ++rr) r[c][rr] = static_cast<float>(m[c][rr]);
  return r;
}

}  // namespace

void write_frame_exr(const std::filesystem::path& file, const FrameImage& img, const FrameMeta& meta) {
  const int w = img.width, h = img.height;
  Imf::Header header(w, h);
  header.compression() = Imf::ZIP_COMPRESSION;
  auto& ch = header.channels();
  for (const char* c : {"R", "G", "B", "A", "N.X", "N.Y", "N.Z"}) ch.insert(c, Imf::Channel(Imf::HALF));
  ch.insert("Z", Imf::Channel(Imf::FLOAT));
  ch.insert("class", Imf::Channel(Imf::UINT));
  ch.insert("instanceId", Imf::Channel(Imf::UINT));
  // OpenEXR camera space: x right, y up, +z forward = GL camera with z negated
  glm::dmat4 flip_z(1.0);
  flip_z[2][2] = -1;
  Imf::addWorldToCamera(header, to_imath(flip_z * meta.view.camera_from_world));
  Imf::addWorldToNDC(header, to_imath(meta.view.clip_from_world));
  header.insert("sylva:focalLength",
                Imf::V2fAttribute(Imath::V2f(float(meta.view.fx), float(meta.view.fy))));
  header.insert("sylva:principalPoint",
                Imf::V2fAttribute(Imath::V2f(float(meta.view.cx), float(meta.view.cy))));
  header.insert("sylva:frame", Imf::IntAttribute(meta.frame));
  header.insert("sylva:seed", Imf::StringAttribute(std::to_string(meta.seed)));
  header.insert("sylva:recipeHash", Imf::StringAttribute(meta.recipe_hash));
  header.insert("sylva:generator", Imf::StringAttribute(kGenerator));
  header.insert("sylva:fingerprint", Imf::StringAttribute(meta.fingerprint));
  header.insert("sylva:depth", Imf::StringAttribute("Z: planar view-space depth in metres; +inf on sky"));
  header.insert("sylva:normals", Imf::StringAttribute("N: world space (y up), unit, surface normal"));

  const size_t n = static_cast<size_t>(w) * h;
  SYLVA_CHECK_EQ(img.rgba.size(), n * 4);
  Imf::FrameBuffer fb;
  auto px = [](const void* p) { return const_cast<char*>(static_cast<const char*>(p)); };
  const char* rgba_names[4] = {"R", "G", "B", "A"};
  for (int c = 0; c < 4; ++c)
    fb.insert(rgba_names[c], Imf::Slice(Imf::HALF, px(img.rgba.data() + c), 8, 8 * w));
  const char* n_names[3] = {"N.X", "N.Y", "N.Z"};
  for (int c = 0; c < 3; ++c)
    fb.insert(n_names[c], Imf::Slice(Imf::HALF, px(img.normal.data() + c), 6, 6 * w));
  fb.insert("Z", Imf::Slice(Imf::FLOAT, px(img.depth.data()), 4, 4 * w));
  fb.insert("class", Imf::Slice(Imf::UINT, px(img.cls.data()), 4, 4 * w));
  fb.insert("instanceId", Imf::Slice(Imf::UINT, px(img.instance.data()), 4, 4 * w));

  AtomicPath out(file);
  try {
    Imf::OutputFile exr(out.temp().c_str(), header);
    exr.setFrameBuffer(fb);
    exr.writePixels(h);
  } catch (const std::exception& e) {
    throw IoError("cannot write " + file.string() + ": " + e.what());
  }
  out.commit();
}

void write_preview_png(const std::filesystem::path& file, const FrameImage& img) {
  AtomicPath out(file);
  auto png = OIIO::ImageOutput::create(out.temp().string());
  if (!png) throw IoError("cannot create " + file.string() + ": " + OIIO::geterror());
  OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::UINT8);
  spec.attribute("Software", kGenerator);
  // zlib's fastest level: a preview is looked at, not archived, and level 6 (libpng's default)
  // spent ~150 ms more per 1400×780 frame for a file 4 % smaller
  spec.attribute("png:compressionLevel", 1);
  if (!png->open(out.temp().string(), spec) ||
      !png->write_image(OIIO::TypeDesc::UINT8, img.preview.data()) || !png->close())
    throw IoError("cannot write " + file.string() + ": " + png->geterror());
  out.commit();
}

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

FrameWriter::~FrameWriter() {
  if (!pending_.valid()) return;
  try {
    pending_.get();
  } catch (...) {
    // an error of the last write is reported by finish(); here the run is failing already
  }
}

double FrameWriter::finish() {
  if (!pending_.valid()) return 0;
  const auto t0 = std::chrono::steady_clock::now();
  last_write_ms_ = pending_.get();  // rethrows the write's error
  return ms_since(t0);
}

double FrameWriter::write(FrameImage& image, const FrameMeta& meta,
                          const std::filesystem::path& exr, const std::filesystem::path& png) {
  const double waited = finish();
  std::swap(held_, image);
  auto job = [this, meta, exr, png] {
    const auto t0 = std::chrono::steady_clock::now();
    write_frame_exr(exr, held_, meta);
    if (!png.empty()) write_preview_png(png, held_);
    return ms_since(t0);
  };
  if (background_) {
    // a thread of its own, not a TBB task: a render thread waiting inside a parallel loop
    // could otherwise steal the write and stall the frame for its whole length
    pending_ = std::async(std::launch::async, job);
  } else {
    last_write_ms_ = job();
  }
  return waited;
}

bool frame_is_current(const std::filesystem::path& file, const std::string& fingerprint) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return false;
  try {
    Imf::InputFile in(file.c_str());
    if (!in.isComplete()) return false;
    const auto* a = in.header().findTypedAttribute<Imf::StringAttribute>("sylva:fingerprint");
    if (!a || a->value() != fingerprint) return false;
    // isComplete() trusts the offset table; a file cut short still has one. Decoding the
    // first and the last scanline of one channel reads the first and the last chunk.
    const Imath::Box2i dw = in.header().dataWindow();
    std::vector<uint16_t> row(static_cast<size_t>(dw.max.x - dw.min.x + 1));
    Imf::FrameBuffer fb;
    fb.insert("A", Imf::Slice(Imf::HALF, reinterpret_cast<char*>(row.data()) - dw.min.x * 2, 2, 0));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.min.y);
    in.readPixels(dw.max.y, dw.max.y);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

namespace {
nlohmann::ordered_json matrix_json(const glm::dmat4& m) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int c = 0; c < 4; ++c) row.push_back(m[c][r]);
    rows.push_back(row);
  }
  return rows;
}
nlohmann::ordered_json frame_json(const FrameMeta& f) {
  const CameraView& v = f.view;
  nlohmann::ordered_json j;
  j["frame"] = f.frame;
  j["file"] = dataset::frame_exr_name(f.frame);
  j["width"] = v.width;
  j["height"] = v.height;
  j["fx"] = v.fx, j["fy"] = v.fy, j["cx"] = v.cx, j["cy"] = v.cy;
  j["K"] = {{v.fx, 0.0, v.cx}, {0.0, v.fy, v.cy}, {0.0, 0.0, 1.0}};
  j["world_from_camera_opencv"] = matrix_json(v.world_from_camera_cv());
  j["camera_from_world_opencv"] = matrix_json(glm::inverse(v.world_from_camera_cv()));
  j["world_from_camera_opengl"] = matrix_json(v.world_from_camera_gl());
  j["pose"] = {{"position", {v.pose.position.x, v.pose.position.y, v.pose.position.z}},
               {"yaw", v.pose.yaw}, {"pitch", v.pose.pitch}, {"roll", v.pose.roll}, {"fov", v.pose.fov}};
  j["fingerprint"] = f.fingerprint;
  return j;
}

// An exclusive flock(2) on a lock file, released by the destructor (and by the kernel when
// the process dies, so a killed chunk never leaves the shot locked).
class FileLock {
 public:
  explicit FileLock(const std::filesystem::path& file) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot open the lock file " + file.string() + ": " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd_);
      throw IoError("cannot lock " + file.string() + ": " + std::strerror(e));
    }
  }
  ~FileLock() { ::close(fd_); }  // closing releases the lock
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_ = -1;
};

nlohmann::ordered_json cameras_document(const std::vector<nlohmann::ordered_json>& records) {
  nlohmann::ordered_json j;
  j["generator"] = kGenerator;
  j["conventions"] = {
      {"world", "metres, right-handed, y up"},
      {"opencv", "camera axes x right, y down, z forward; K with the pixel origin at the top-left corner of the top-left pixel (subtract 0.5 from cx, cy for pixel-centre coordinates)"},
      {"opengl", "camera axes x right, y up, z backward (NeRF / Blender transform_matrix)"},
      {"matrices", "4x4, row-major nested lists; world_from_camera maps camera to world"},
      {"depth", "EXR Z is planar depth along the camera's forward axis, metres"}};
  j["frames"] = records;
  return j;
}

// The records of an existing cameras.json by frame number; none when the file is missing
// or not ours (it is regenerated from the frames on disk).
std::map<int, nlohmann::ordered_json> read_camera_records(const std::filesystem::path& file) {
  std::map<int, nlohmann::ordered_json> out;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return out;
  try {
    const nlohmann::ordered_json j = nlohmann::ordered_json::parse(read_file(file));
    for (const auto& r : j.at("frames")) out[r.at("frame").get<int>()] = r;
  } catch (const std::exception& e) {
    log::warn(dataset::kCamerasName, " of the shot is unreadable (", e.what(), "): rewritten");
    out.clear();
  }
  return out;
}
}  // namespace

std::string camera_json(const FrameMeta& meta) { return frame_json(meta).dump(); }

std::string frame_fingerprint(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return "";
  try {
    Imf::InputFile in(file.c_str());
    const auto* a = in.header().findTypedAttribute<Imf::StringAttribute>("sylva:fingerprint");
    return a ? a->value() : "";
  } catch (const std::exception&) {
    return "";
  }
}

void merge_cameras_json(const std::filesystem::path& shot_dir, const std::vector<FrameMeta>& frames,
                        const std::optional<std::vector<int>>& shot) {
  const std::set<int> in_shot = shot ? std::set<int>(shot->begin(), shot->end()) : std::set<int>();
  FileLock lock(shot_dir / dataset::kCamerasLockName);
  const std::filesystem::path file = shot_dir / dataset::kCamerasName;
  std::map<int, nlohmann::ordered_json> records;
  for (auto& [frame, r] : read_camera_records(file)) {
    // the frame file is named by the layout, never by the record's "file" text
    const std::string fingerprint = r.contains("fingerprint") && r["fingerprint"].is_string()
                                        ? r["fingerprint"].get<std::string>() : "";
    if ((shot && !in_shot.count(frame)) || fingerprint.empty() ||
        frame_fingerprint(shot_dir / dataset::frame_exr_name(frame)) != fingerprint)
      continue;
    records.emplace(frame, std::move(r));
  }
  for (const FrameMeta& f : frames) records.insert_or_assign(f.frame, frame_json(f));
  std::vector<nlohmann::ordered_json> sorted;
  for (auto& [frame, r] : records) sorted.push_back(std::move(r));
  write_file_atomic(file, cameras_document(sorted).dump(2) + "\n");
}

void write_classes_json(const std::filesystem::path& file) {
  nlohmann::ordered_json j;
  nlohmann::ordered_json classes = nlohmann::ordered_json::array();
  for (uint32_t c = 0; c < kClassCount; ++c)
    classes.push_back({{"id", c}, {"name", class_name(static_cast<SemanticClass>(c))}});
  j["classes"] = classes;
  j["instance_id_ranges"] = {
      {{"first", 0}, {"last", kTreeIdEnd - 1}, {"what", "trees: plant id of ecosystem/plants.csv"}},
      {{"first", kTerrainIdBase}, {"last", kCoverIdBase - 1}, {"what", "terrain tiles: 2^30 + tile index"}},
      {{"first", kCoverIdBase}, {"last", kNoInstance - 1}, {"what", "ground cover: 2^31 + instance index; the class channel gives the type"}},
      {{"first", kNoInstance}, {"last", kNoInstance}, {"what", "sky / nothing"}}};
  write_file_atomic(file, j.dump(2) + "\n");
}

}  // namespace sylva::render
