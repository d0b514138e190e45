#include "pipeline/materials/image.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <OpenImageIO/imageio.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"

namespace sylva::materials {

namespace {

int wrap_index(int i, int n) {
  int r = i % n;
  return r < 0 ? r + n : r;
}

void write_oiio(const std::filesystem::path& file, const OIIO::ImageSpec& spec,
                OIIO::TypeDesc type, const void* pixels) {
  if (!file.parent_path().empty()) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
  }
  AtomicPath out(file);
  auto writer = OIIO::ImageOutput::create(out.temp().string());
  if (!writer) throw IoError("cannot create an image writer for " + file.string() + ": " +
                             OIIO::geterror());
  if (!writer->open(out.temp().string(), spec))
    throw IoError("cannot open " + file.string() + " for writing: " + writer->geterror());
  if (!writer->write_image(type, pixels))
    throw IoError("cannot write " + file.string() + ": " + writer->geterror());
  if (!writer->close()) throw IoError("cannot close " + file.string() + ": " + writer->geterror());
  out.commit();
}

}  // namespace

float Image::wrapped(int x, int y, int c) const {
  return at(wrap_index(x, width), wrap_index(y, height), c);
}

float Image::clamped(int x, int y, int c) const {
  return at(std::clamp(x, 0, width - 1), std::clamp(y, 0, height - 1), c);
}

float srgb_encode(float linear) {
  float v = std::clamp(linear, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

float srgb_decode(float encoded) {
  float v = std::clamp(encoded, 0.0f, 1.0f);
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

void write_png(const Image& image, const std::filesystem::path& file, Encoding encoding) {
  SYLVA_CHECK(image.channels >= 1 && image.channels <= 4);
  SYLVA_CHECK_EQ(image.data.size(), static_cast<size_t>(image.width) * image.height * image.channels);
  std::vector<uint8_t> bytes(image.data.size());
  const int colour_channels = image.channels == 4 || image.channels == 2 ? image.channels - 1
                                                                          : image.channels;
  for (size_t i = 0; i < image.data.size(); ++i) {
    int c = static_cast<int>(i % static_cast<size_t>(image.channels));
    float v = image.data[i];
    if (encoding == Encoding::kSrgb && c < colour_channels) v = srgb_encode(v);
    v = std::clamp(v, 0.0f, 1.0f);
    bytes[i] = static_cast<uint8_t>(std::lround(v * 255.0f));
  }
  OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::UINT8);
  spec.attribute("oiio:ColorSpace", encoding == Encoding::kSrgb ? "sRGB" : "linear");
  spec.attribute("Software", "sylva materials");
  write_oiio(file, spec, OIIO::TypeDesc::UINT8, bytes.data());
}

void write_exr(const Image& image, const std::filesystem::path& file) {
  SYLVA_CHECK(image.channels >= 1 && image.channels <= 4);
  OIIO::ImageSpec spec(image.width, image.height, image.channels, OIIO::TypeDesc::FLOAT);
  if (image.channels == 1) spec.channelnames = {"Y"};
  if (image.channels == 2) spec.channelnames = {"Y", "A"};
  spec.attribute("compression", "zip");
  spec.attribute("Software", "sylva materials");
  write_oiio(file, spec, OIIO::TypeDesc::FLOAT, image.data.data());
}

Image read_image(const std::filesystem::path& file, bool decode_srgb) {
  require_regular_file(file);  // OIIO would block on a FIFO
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw IoError("cannot read the image " + file.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image img(spec.width, spec.height, std::min(spec.nchannels, 4));
  if (!in->read_image(0, 0, 0, img.channels, OIIO::TypeDesc::FLOAT, img.data.data()))
    throw IoError("cannot read the pixels of " + file.string() + ": " + in->geterror());
  const bool is_8bit = spec.format == OIIO::TypeDesc::UINT8;
  in->close();
  if (decode_srgb && is_8bit) {
    const int colour = img.channels == 4 || img.channels == 2 ? img.channels - 1 : img.channels;
    for (size_t i = 0; i < img.data.size(); ++i)
      if (static_cast<int>(i % static_cast<size_t>(img.channels)) < colour)
        img.data[i] = srgb_decode(img.data[i]);
  }
  return img;
}

Image normal_from_height(const Image& height, double strength, bool wrap) {
  SYLVA_CHECK_EQ(height.channels, 1);
  Image n(height.width, height.height, 3);
  auto h = [&](int x, int y) {
    return static_cast<double>(wrap ? height.wrapped(x, y, 0) : height.clamped(x, y, 0));
  };
  parallel_rows(height.height, [&](int y) {
    for (int x = 0; x < height.width; ++x) {
      double dhdx = 0.5 * (h(x + 1, y) - h(x - 1, y));     // towards image right
      double dhdup = 0.5 * (h(x, y - 1) - h(x, y + 1));    // towards image top
      double nx = -strength * dhdx, ny = -strength * dhdup, nz = 1.0;
      double len = std::sqrt(nx * nx + ny * ny + nz * nz);
      float* p = n.px(x, y);
      p[0] = static_cast<float>(0.5 + 0.5 * nx / len);
      p[1] = static_cast<float>(0.5 + 0.5 * ny / len);
      p[2] = static_cast<float>(0.5 + 0.5 * nz / len);
    }
  });
  return n;
}

Image gaussian_blur(const Image& image, double sigma, bool wrap) {
  if (sigma <= 0) return image;
  const int radius = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
  std::vector<double> w(static_cast<size_t>(2 * radius + 1));
  double sum = 0;
  for (int k = -radius; k <= radius; ++k)
    sum += w[static_cast<size_t>(k + radius)] = std::exp(-0.5 * k * k / (sigma * sigma));
  for (double& x : w) x /= sum;
  const int C = image.channels;
  auto pass = [&](const Image& src, bool horizontal) {
    Image dst(src.width, src.height, C);
    parallel_rows(src.height, [&](int y) {
      for (int x = 0; x < src.width; ++x)
        for (int c = 0; c < C; ++c) {
          double acc = 0;
          for (int k = -radius; k <= radius; ++k) {
            int sx = horizontal ? x + k : x, sy = horizontal ? y : y + k;
            acc += w[static_cast<size_t>(k + radius)] *
                   (wrap ? src.wrapped(sx, sy, c) : src.clamped(sx, sy, c));
          }
          dst.at(x, y, c) = static_cast<float>(acc);
        }
    });
    return dst;
  };
  return pass(pass(image, true), false);
}

}  // namespace sylva::materials
