#pragma once
// Periodic noise for tileable textures.
//
// Every function takes texture coordinates (u, v) and integer lattice periods; the lattice
// is wrapped modulo the period, so f(u + 1, v) = f(u, v) = f(u, v + 1) exactly (the value
// depends on u only through the lattice cell index mod period and the fractional position,
// and integer periods make both identical at u and u + 1 up to the rounding of u·period,
// which is exact for texel centres of power-of-two sizes).
//
// Lattice values come from a counter-based RandomStream keyed by the material's key (rng.h):
// the noise is a pure function of (key, lattice point), so any thread may evaluate any texel.
// Gradient noise after Perlin (2002, "Improving noise": quintic fade, gradients from a fixed
// table); cellular noise after Worley (1996, "A cellular texture basis function").
// Thread-safety: all functions are pure.

#include <cstdint>

namespace sylva::materials {

// Gradient noise at lattice coordinates (x, y), periodic with (period_x, period_y) lattice
// cells. Values in about [-1, 1].
double gradient_noise(uint64_t key, double x, double y, int period_x, int period_y);

// Fractal sum of gradient noise over texture coordinates (u, v) ∈ [0, 1)² with period 1:
// octave k has period (cells_x·2^k, cells_y·2^k) and amplitude gain^k, normalised so the
// sum stays in about [-1, 1].
double fbm(uint64_t key, double u, double v, int cells_x, int cells_y, int octaves,
           double gain = 0.5);

// Ridged variant: 1 - |noise| per octave, in about [0, 1].
double ridged_fbm(uint64_t key, double u, double v, int cells_x, int cells_y, int octaves,
                  double gain = 0.5);

// Worley cellular noise on a periodic jittered grid of cells_x × cells_y cells over the unit
// square. Distances are measured in cell units (so cells_x ≠ cells_y gives elongated cells).
struct CellSample {
  double f1 = 0, f2 = 0;  // distances to the nearest and second-nearest feature points
  uint64_t id = 0;        // stable id of the nearest cell (for per-cell colours)
  double dx = 0, dy = 0;  // offset from the nearest feature point, cell units
};
CellSample cellular(uint64_t key, double u, double v, int cells_x, int cells_y,
                    double jitter = 0.9);

// Uniform [0, 1) hash of (key, a, b): a pure function for per-item random values.
double hash01(uint64_t key, uint64_t a, uint64_t b = 0);

// A cheap sub-key (value `id` of the counter-based stream `key`), for the many noise layers
// a texel evaluates; derive_key (XXH3) is kept for stream keys of whole items.
uint64_t subkey(uint64_t key, uint64_t id);

}  // namespace sylva::materials
