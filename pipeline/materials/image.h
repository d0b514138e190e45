#pragma once
// Float images for procedural materials and skies, and their PNG/EXR files.
//
// Layout: row-major, row 0 = the TOP of the picture (texture v = 0, the glTF/OpenImageIO
// convention), channels interleaved. Values are LINEAR; an sRGB colour map is converted
// with the sRGB transfer function only when written as an 8-bit PNG (Encoding::kSrgb).
// Thread-safety: an Image is a plain value; concurrent reads are safe.

#include <cstdint>
#include <filesystem>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace sylva::materials {

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<float> data;  // width × height × channels

  Image() = default;
  Image(int w, int h, int c, float fill = 0.0f)
      : width(w), height(h), channels(c),
        data(static_cast<size_t>(w) * static_cast<size_t>(h) * static_cast<size_t>(c), fill) {}

  bool empty() const { return data.empty(); }
  size_t index(int x, int y) const {
    return (static_cast<size_t>(y) * static_cast<size_t>(width) + static_cast<size_t>(x)) *
           static_cast<size_t>(channels);
  }
  float* px(int x, int y) { return data.data() + index(x, y); }
  const float* px(int x, int y) const { return data.data() + index(x, y); }
  float& at(int x, int y, int c) { return data[index(x, y) + static_cast<size_t>(c)]; }
  float at(int x, int y, int c) const { return data[index(x, y) + static_cast<size_t>(c)]; }
  // Periodic (wrapped) access, for tileable maps.
  float wrapped(int x, int y, int c) const;
  // Clamped-to-edge access.
  float clamped(int x, int y, int c) const;
  bool operator==(const Image&) const = default;
};

// How colour channels are stored in an 8-bit PNG. Alpha (4th channel) is always linear.
enum class Encoding {
  kLinear,  // data values, clamped to [0, 1] (normals, roughness, masks, HL2 coefficients)
  kSrgb,    // colour maps: linear values encoded with the sRGB transfer function
};

float srgb_encode(float linear);  // IEC 61966-2-1 OETF, input clamped to [0, 1]
float srgb_decode(float encoded);

// 8-bit PNG (1–4 channels) written atomically. Throws IoError.
void write_png(const Image& image, const std::filesystem::path& file, Encoding encoding);
// 32-bit float EXR (ZIP, channels R,G,B[,A] or Y), written atomically. Throws IoError.
void write_exr(const Image& image, const std::filesystem::path& file);
// Any format OpenImageIO reads, as float. 8-bit sRGB files (PNG/JPEG) are decoded to linear
// when `decode_srgb` is set. Throws IoError.
Image read_image(const std::filesystem::path& file, bool decode_srgb = false);

// Runs f(y) for every row, in parallel over blocks of `grain` rows. Outputs are bitwise
// identical for any thread count as long as f(y) only writes row y.
template <class F>
void parallel_rows(int height, F&& f, int grain = 8) {
  tbb::parallel_for(tbb::blocked_range<int>(0, height, grain),
                    [&](const tbb::blocked_range<int>& r) {
                      for (int y = r.begin(); y != r.end(); ++y) f(y);
                    });
}

// Tangent-space normal map (rgb = n·0.5 + 0.5) from a height field (one channel, in texels
// of height per texel of distance, scaled by `strength`) by central differences. Axes:
// +X = image right (+u), +Y = image UP (towards row 0, the OpenGL/glTF "green up"
// convention), +Z out of the surface. `wrap` differentiates across the borders periodically
// (tileable maps), otherwise the edge is clamped.
Image normal_from_height(const Image& height, double strength, bool wrap);

// Separable Gaussian blur of every channel (sigma in texels), periodic or clamped borders.
Image gaussian_blur(const Image& image, double sigma, bool wrap);

}  // namespace sylva::materials
