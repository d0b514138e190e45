#include "pipeline/terrain/heightfield.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfDoubleAttribute.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/Iex.h>

#include <algorithm>
#include <cmath>
#include <system_error>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/exr_header.h"
#include "pipeline/terrain/surface_interp.h"
#include "sylva/version.h"

namespace sylva::terrain {

Heightfield::Heightfield(double width, int n)
    : width_(width), n_(n), h_(static_cast<size_t>(n) * static_cast<size_t>(n), 0.0f) {
  SYLVA_CHECK(width > 0);
  SYLVA_CHECK(n >= 2);
}

double Heightfield::grid_coord(int64_t g) const { return detail::GridFrame{width_, n_}.coord(g); }

// The interpolation lives in surface_interp.h, shared with TileSurface (ground_cover.h) so a
// tile's surface regenerated from the noise gives these very bits.
double Heightfield::height(double x, double z) const {
  return detail::triangle_height(detail::GridFrame{width_, n_}, x, z,
                                 [this](int i, int j) { return sample(i, j); });
}

double Heightfield::height_bilinear(double x, double z) const {
  return detail::bilinear_height(detail::GridFrame{width_, n_}, x, z,
                                 [this](int i, int j) { return sample(i, j); });
}

glm::dvec3 Heightfield::normal(double x, double z) const {
  return detail::interpolated_normal(detail::GridFrame{width_, n_}, x, z,
                                     [this](int i, int j) { return sample(i, j); });
}

double Heightfield::min_height() const {
  return h_.empty() ? 0.0 : *std::min_element(h_.begin(), h_.end());
}
double Heightfield::max_height() const {
  return h_.empty() ? 0.0 : *std::max_element(h_.begin(), h_.end());
}

// ---- EXR ------------------------------------------------------------------------------

static constexpr const char* kChannel = "height";

void write_heightmap_exr(const std::filesystem::path& path, const Heightfield& hf) {
  SYLVA_CHECK(hf.resolution() >= 2);
  const int n = hf.resolution();
  AtomicPath tmp(path);
  try {
    Imf::Header header(n, n);
    header.compression() = Imf::ZIP_COMPRESSION;
    header.channels().insert(kChannel, Imf::Channel(Imf::FLOAT));
    header.insert("sylva:width", Imf::DoubleAttribute(hf.width()));
    header.insert("sylva:originX", Imf::DoubleAttribute(-0.5 * hf.width()));
    header.insert("sylva:originZ", Imf::DoubleAttribute(-0.5 * hf.width()));
    header.insert("sylva:spacing", Imf::DoubleAttribute(hf.spacing()));
    header.insert("sylva:noise", Imf::StringAttribute(hf.noise_description));
    header.insert("sylva:seed", Imf::StringAttribute(hf.seed));
    header.insert("sylva:generator", Imf::StringAttribute(std::string(kGenerator)));
    header.insert("sylva:layout",
                  Imf::StringAttribute("pixel (i, j) = height (m) at x = originX + i*spacing, "
                                       "z = originZ + j*spacing; y up"));
    Imf::OutputFile out(tmp.temp().c_str(), header, 1);
    Imf::FrameBuffer fb;
    // OpenEXR's slice API takes a non-const base pointer; it only reads when writing.
    char* base = reinterpret_cast<char*>(const_cast<float*>(hf.samples().data()));
    fb.insert(kChannel, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * n));
    out.setFrameBuffer(fb);
    out.writePixels(n);
  } catch (const Iex::BaseExc& e) {
    throw IoError("cannot write " + path.string() + ": " + e.what());
  }
  tmp.commit();
}

Heightfield read_heightmap_exr(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw IoError("cannot open heightmap " + path.string() + ": no such file");
  const std::string name = path.string();
  check_exr_header(path);  // before OpenEXR believes the sizes its header claims
  try {
    Imf::InputFile in(path.c_str(), 1);
    const Imf::Header& h = in.header();
    auto box = h.dataWindow();
    const int w = box.max.x - box.min.x + 1, hgt = box.max.y - box.min.y + 1;
    if (w != hgt || w < 2)
      throw InputError(SourceLoc{name}, "a heightmap is square with at least 2×2 samples; found " +
                                            std::to_string(w) + "×" + std::to_string(hgt));
    if (w > kMaxHeightmapSide)
      throw InputError(SourceLoc{name}, "a heightmap of " + std::to_string(w) + "×" + std::to_string(w) +
                                            " samples is larger than the limit of " +
                                            std::to_string(kMaxHeightmapSide) + " per side");
    const Imf::Compression comp = h.compression();
    if (comp != Imf::NO_COMPRESSION && comp != Imf::RLE_COMPRESSION && comp != Imf::ZIPS_COMPRESSION &&
        comp != Imf::ZIP_COMPRESSION && comp != Imf::PIZ_COMPRESSION)
      throw InputError(SourceLoc{name}, "heights must be stored losslessly (NONE, RLE, ZIPS, ZIP or PIZ "
                                        "compression; Sylva writes ZIP); this file uses compression " +
                                            std::to_string(static_cast<int>(comp)));
    const auto* wa = h.findTypedAttribute<Imf::DoubleAttribute>("sylva:width");
    if (!wa || !(wa->value() > 0))
      throw InputError(SourceLoc{name}, "missing or invalid 'sylva:width' attribute (not a "
                                        "Sylva heightmap?)");
    if (!h.channels().findChannel(kChannel))
      throw InputError(SourceLoc{name}, "no channel 'height'");
    if (h.channels().findChannel(kChannel)->type != Imf::FLOAT)
      throw InputError(SourceLoc{name}, "channel 'height' must be 32-bit float");
    Heightfield hf(wa->value(), w);
    if (const auto* s = h.findTypedAttribute<Imf::StringAttribute>("sylva:noise"))
      hf.noise_description = s->value();
    if (const auto* s = h.findTypedAttribute<Imf::StringAttribute>("sylva:seed"))
      hf.seed = s->value();
    Imf::FrameBuffer fb;
    char* base = reinterpret_cast<char*>(hf.samples().data()) -
                 (static_cast<ptrdiff_t>(box.min.x) + static_cast<ptrdiff_t>(box.min.y) * w) *
                     static_cast<ptrdiff_t>(sizeof(float));
    fb.insert(kChannel, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * w));
    in.setFrameBuffer(fb);
    in.readPixels(box.min.y, box.max.y);
    for (float v : hf.samples())
      if (!std::isfinite(v)) throw InputError(SourceLoc{name}, "non-finite height sample");
    return hf;
  } catch (const Iex::BaseExc& e) {
    throw InputError(SourceLoc{name}, std::string("not a readable EXR heightmap: ") + e.what());
  }
}

}  // namespace sylva::terrain
