// Reading a rendered shot: cameras.json and the frames' ground truth.
#include <Imath/ImathBox.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_header.h"
#include "stages/dataset/outputs.h"
#include "stages/dataset/writers.h"

namespace sylva::dataset_writers {

namespace fs = std::filesystem;

namespace {

glm::dmat4 matrix_of(const nlohmann::json& rows) {
  glm::dmat4 m(1.0);
  if (!rows.is_array() || rows.size() != 4) throw std::runtime_error("a 4x4 matrix expected");
  for (int r = 0; r < 4; ++r) {
    const auto& row = rows.at(r);
    if (!row.is_array() || row.size() != 4) throw std::runtime_error("a 4x4 matrix expected");
    for (int c = 0; c < 4; ++c) m[c][r] = row.at(c).get<double>();
  }
  return m;
}

}  // namespace

std::vector<ShotCamera> read_cameras_json(const fs::path& file) {
  const std::string text = read_file(file);
  std::vector<ShotCamera> out;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    for (const auto& r : j.at("frames")) {
      ShotCamera c;
      c.frame = r.at("frame").get<int>();
      c.width = r.at("width").get<int>();
      c.height = r.at("height").get<int>();
      c.fx = r.at("fx").get<double>(), c.fy = r.at("fy").get<double>();
      c.cx = r.at("cx").get<double>(), c.cy = r.at("cy").get<double>();
      c.world_from_cv = matrix_of(r.at("world_from_camera_opencv"));
      c.world_from_gl = matrix_of(r.at("world_from_camera_opengl"));
      c.cv_from_world = glm::inverse(c.world_from_cv);
      if (r.contains("fingerprint") && r["fingerprint"].is_string())
        c.fingerprint = r["fingerprint"].get<std::string>();
      if (c.width <= 0 || c.height <= 0 || !(c.fx > 0) || !(c.fy > 0) || !std::isfinite(c.cx) ||
          !std::isfinite(c.cy))
        throw std::runtime_error("frame " + std::to_string(c.frame) + ": bad intrinsics");
      out.push_back(std::move(c));
    }
  } catch (const std::exception& e) {
    throw InputError(SourceLoc{file.string()}, std::string("not a cameras.json of sylva-render: ") +
                                                   e.what() + "; rerender the shot to rewrite it");
  }
  return out;
}

FrameData read_frame(const fs::path& exr, const fs::path& preview, int frame) {
  FrameData f;
  f.frame = frame;
  require_regular_file(exr);
  check_exr_header(exr);
  try {
    Imf::InputFile in(exr.c_str());
    const Imath::Box2i dw = in.header().dataWindow();
    f.width = dw.max.x - dw.min.x + 1;
    f.height = dw.max.y - dw.min.y + 1;
    const auto& ch = in.header().channels();
    for (const char* name : {"Z", "class", "instanceId"})
      if (!ch.findChannel(name))
        throw IoError(exr.string() + ": no channel '" + name + "' (not a frame of sylva-render)");
    const size_t n = static_cast<size_t>(f.width) * f.height;
    f.z.resize(n);
    f.cls.resize(n);
    f.instance.resize(n);
    const ptrdiff_t origin =
        static_cast<ptrdiff_t>(dw.min.x) + static_cast<ptrdiff_t>(dw.min.y) * f.width;
    auto base = [&](auto* p) { return reinterpret_cast<char*>(p - origin); };
    Imf::FrameBuffer fb;
    fb.insert("Z", Imf::Slice(Imf::FLOAT, base(f.z.data()), 4, 4 * static_cast<size_t>(f.width)));
    fb.insert("class",
              Imf::Slice(Imf::UINT, base(f.cls.data()), 4, 4 * static_cast<size_t>(f.width)));
    fb.insert("instanceId",
              Imf::Slice(Imf::UINT, base(f.instance.data()), 4, 4 * static_cast<size_t>(f.width)));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError("cannot read " + exr.string() + ": " + e.what());
  }
  if (!preview.empty()) {
    require_regular_file(preview);
    int w = 0, h = 0;
    f.rgb = detail::read_png_rgb8(preview, w, h);
    if (w != f.width || h != f.height)
      throw IoError(preview.string() + " is " + std::to_string(w) + "x" + std::to_string(h) +
                    ", its EXR " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                    ": rerender the frame");
  }
  return f;
}

}  // namespace sylva::dataset_writers
