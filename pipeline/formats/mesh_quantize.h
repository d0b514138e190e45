#pragma once
// Quantisation grids of the compact mesh format (mesh .glb version 2, FORMATS.md "Tree
// meshes" and "Terrain tiles and ground-cover meshes").
//
// A grid is a power of two 2^e (metres for positions, texture units for uvs). A value v is
// stored as the integer q = round(v·2^-e) (half away from zero; a file stores q − o with an
// integer offset o per mesh or primitive) and read back as q·2^e, which float represents
// exactly because |q| ≤ 2^24. The value read back therefore depends on v and e only, not on
// the offset or on the other vertices:
//  * two meshes quantised on the same grid keep bitwise-equal vertices bitwise equal (the
//    shared edges of neighbouring terrain tiles, whose grid comes from the tile size);
//  * a value read back is on its grid, so writing and reading it again changes nothing.
// Error per component: at most half a step.
//
// Thread-safe: pure functions.

#include <cstdint>
#include <span>

namespace sylva::quant {

inline constexpr int64_t kMaxSteps = 65535;             // q − o fits uint16
inline constexpr int64_t kMaxMagnitude = int64_t{1} << 24;  // |q|: q·2^e exact in float
inline constexpr double kMaxValue = 1e30;               // |coordinate| a mesh may hold
inline constexpr int kMinExponent = -100;               // finest grid ever chosen

// Extent of one component over a set of values.
struct Range {
  double lo = 0, hi = 0;  // lo > hi: empty
  bool empty = true;
  void add(double v);
  double max_abs() const;
};

// round(v·2^-e) and its value on the grid, round(v·2^-e)·2^e.
int64_t steps(double v, int e);
double snap(double v, int e);

// Whether every component's values, quantised on 2^e, span at most kMaxSteps steps and
// stay within ±kMaxMagnitude steps of zero.
bool fits(std::span<const Range> ranges, int e);
// Only the magnitude condition.
bool exact_in_float(std::span<const Range> ranges, int e);

// The finest grid on which `ranges` fit: the smallest e ≥ ⌈log2 max(L/65535, M/2^24)⌉ − 1
// that fits, where L is the largest extent and M the largest magnitude (0 when every
// range is empty or a single zero). Values already on a grid 2^e get back e or a finer
// grid that holds them exactly.
int finest_grid(std::span<const Range> ranges);

// The finest position grid of a mesh that is not a terrain tile: 2^-11 m (an error of at
// most 0.25 mm; a 0.6 m grass blade or a 3 m sapling needs no finer).
inline constexpr int kPositionMinExponent = -11;

// The grid of one texture-coordinate axis: the finest that fits, but never finer than
// 2^kUvMinExponent texture units (an error of at most 2^-13 of a texture repeat, an eighth
// of a texel of a 1024-pixel texture): a leaf's uvs span one repeat, and the steps below
// that only cost bits.
inline constexpr int kUvMinExponent = -12;
int uv_grid(std::span<const Range> ranges);

// The grid of a terrain tile whose side is `side` metres: 2^⌈log2(4·side/65535)⌉, the same
// for every tile of a quadtree level, leaving heights a span of 4 sides (a tile whose
// height span is larger is stored as floats on the same grid). Then coarsened until
// `ranges` are exact in float (never for real terrains: coordinates < 2^24 steps).
int tile_grid(double side, std::span<const Range> ranges);

}  // namespace sylva::quant
