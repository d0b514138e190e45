#pragma once
// The terrain surface as a sampled heightfield: what sylva-terrain writes as
// `heightmap.exr` and what the ecosystem, the ground cover and camera placement query.
//
// Frame: metres, y up; the square [-w/2, w/2]² in (x, z) centred at the origin. Samples are
// vertex-centred: sample (i, j), 0 ≤ i, j < n, lies at
//   x = -w/2 + i·(w/(n-1)),  z = -w/2 + j·(w/(n-1))       (grid_coord())
// which are exactly the vertex positions of the leaf tiles, so height() at a sample is the
// tile vertex height bit for bit.
//
// height() interpolates over the same triangles as the tile meshes (each grid cell split
// along the diagonal from (i+1, j) to (i, j+1)), so an object placed at height(x, z) sits on
// the rendered surface. height_bilinear() is the smoother bilinear interpolant; normal()
// interpolates central-difference normals bilinearly. Points outside the square are clamped
// to its edge. Thread-safety: const queries may run concurrently.
//
// EXR layout (FORMATS.md "Heightmap"): one FLOAT channel "height", ZIP compression, pixel
// (i, j) = sample (i, j) (row j runs along +z), header attributes sylva:width,
// sylva:originX, sylva:originZ, sylva:spacing (double), sylva:noise, sylva:seed,
// sylva:generator (string).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

namespace sylva::terrain {

// Reading a heightmap (read_heightmap_exr): at most this many samples per side (2^15 + 1:
// depth 10 with 33-vertex leaf tiles; 4 GiB of floats), stored losslessly (NONE, RLE,
// ZIPS, ZIP or PIZ compression). A small file whose header claims a large data window is
// refused before anything is allocated (check_exr_header: pixels the file cannot hold).
inline constexpr int kMaxHeightmapSide = (1 << 15) + 1;

class Heightfield {
 public:
  Heightfield() = default;
  // `n` samples per side over a square of side `width` centred at the origin.
  Heightfield(double width, int n);

  double width() const { return width_; }
  int resolution() const { return n_; }
  double spacing() const { return width_ / (n_ - 1); }
  // World coordinate of grid line `g` (also valid outside [0, n-1]).
  double grid_coord(int64_t g) const;

  float sample(int i, int j) const { return h_[static_cast<size_t>(j) * n_ + i]; }
  float& at(int i, int j) { return h_[static_cast<size_t>(j) * n_ + i]; }
  const std::vector<float>& samples() const { return h_; }
  std::vector<float>& samples() { return h_; }

  // Height on the tile triangles (see above), metres.
  double height(double x, double z) const;
  double height_bilinear(double x, double z) const;
  // Unit upward normal, bilinear over central-difference normals of the samples.
  glm::dvec3 normal(double x, double z) const;
  double min_height() const;
  double max_height() const;

  // Provenance written into the EXR header.
  std::string noise_description;  // canonical "key = value" lines of the noise parameters
  std::string seed;               // decimal

 private:
  double width_ = 0;
  int n_ = 0;
  std::vector<float> h_;
};

// Atomic write (IoError on failure).
void write_heightmap_exr(const std::filesystem::path& path, const Heightfield& hf);
// IoError when the file cannot be opened, InputError when it is not a Sylva heightmap.
Heightfield read_heightmap_exr(const std::filesystem::path& path);

}  // namespace sylva::terrain
