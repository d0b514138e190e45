#include "stages/ecosystem/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace sylva::ecosystem {

std::vector<Neighbour> nearest_neighbours(const std::vector<double>& x,
                                          const std::vector<double>& z, double width) {
  const size_t n = x.size();
  std::vector<Neighbour> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = {static_cast<uint32_t>(i), std::numeric_limits<double>::infinity()};
  if (n < 2) return out;
  // About two points per cell.
  const double half = 0.5 * width;
  int side = std::clamp(static_cast<int>(std::sqrt(static_cast<double>(n) / 2.0)), 1, 2048);
  const double cell = width / side;
  auto coord = [&](double v) {
    return std::clamp(static_cast<int>(std::floor((v + half) / cell)), 0, side - 1);
  };
  std::vector<uint32_t> start(static_cast<size_t>(side) * side + 1, 0), items(n), cell_of(n);
  for (size_t i = 0; i < n; ++i) {
    cell_of[i] = static_cast<uint32_t>(coord(z[i]) * side + coord(x[i]));
    ++start[cell_of[i] + 1];
  }
  for (size_t c = 0; c + 1 < start.size(); ++c) start[c + 1] += start[c];
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (size_t i = 0; i < n; ++i) items[fill[cell_of[i]]++] = static_cast<uint32_t>(i);

  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      int cx = coord(x[i]), cz = coord(z[i]);
      double best2 = std::numeric_limits<double>::infinity();
      uint32_t best = static_cast<uint32_t>(i);
      for (int ring = 0; ring < side; ++ring) {
        for (int bz = cz - ring; bz <= cz + ring; ++bz) {
          if (bz < 0 || bz >= side) continue;
          bool edge_row = bz == cz - ring || bz == cz + ring;
          int step = edge_row ? 1 : 2 * ring;
          for (int bx = cx - ring; bx <= cx + ring; bx += std::max(step, 1)) {
            if (bx < 0 || bx >= side) continue;
            size_t c = static_cast<size_t>(bz) * side + bx;
            for (uint32_t k = start[c]; k < start[c + 1]; ++k) {
              uint32_t j = items[k];
              if (j == i) continue;
              double dx = x[i] - x[j], dz = z[i] - z[j];
              double d2 = dx * dx + dz * dz;
              if (d2 < best2 || (d2 == best2 && j < best)) best2 = d2, best = j;
            }
          }
        }
        // Points in ring + 1 or further are at least ring·cell away.
        double reach = static_cast<double>(ring) * cell;
        if (best != i && best2 < reach * reach) break;
      }
      out[i] = {best, std::sqrt(best2)};
    }
  });
  return out;
}

namespace {
std::optional<double> clark_evans(double mean_nn, int64_t n, double width) {
  if (n < 2 || width <= 0) return std::nullopt;
  double nn = static_cast<double>(n);
  double area = width * width, perimeter = 4.0 * width;
  double expected = 0.5 * std::sqrt(area / nn) + (0.0514 + 0.041 / std::sqrt(nn)) * perimeter / nn;
  return mean_nn / expected;
}
}  // namespace

PatternStats pattern_stats(const std::vector<PlantState>& plants, size_t species_count,
                           double width) {
  PatternStats st;
  st.count = static_cast<int64_t>(plants.size());
  st.species.resize(species_count);
  std::vector<double> x(plants.size()), z(plants.size());
  for (size_t i = 0; i < plants.size(); ++i) x[i] = plants[i].x, z[i] = plants[i].z;

  // Per species.
  for (size_t s = 0; s < species_count; ++s) {
    std::vector<double> sx, sz;
    for (const PlantState& p : plants)
      if (static_cast<size_t>(p.species) == s) sx.push_back(p.x), sz.push_back(p.z);
    SpeciesPattern& sp = st.species[s];
    sp.count = static_cast<int64_t>(sx.size());
    if (sx.size() < 2) continue;
    auto nn = nearest_neighbours(sx, sz, width);
    double sum = 0;
    for (const Neighbour& v : nn) sum += v.distance;
    sp.mean_nn_distance = sum / static_cast<double>(nn.size());
    sp.clark_evans = clark_evans(*sp.mean_nn_distance, sp.count, width);
  }

  // All plants.
  if (plants.size() < 2) return st;
  auto nn = nearest_neighbours(x, z, width);
  double sum = 0;
  int64_t same = 0;
  for (size_t i = 0; i < nn.size(); ++i) {
    sum += nn[i].distance;
    if (plants[nn[i].index].species == plants[i].species) ++same;
  }
  double n = static_cast<double>(plants.size());
  st.clark_evans_all = clark_evans(sum / n, st.count, width);
  st.nn_same_fraction = static_cast<double>(same) / n;
  double expected = 0;
  for (const SpeciesPattern& sp : st.species) {
    double c = static_cast<double>(sp.count);
    expected += c * (c - 1.0);
  }
  expected /= n * (n - 1.0);
  st.nn_same_expected = expected;
  if (expected < 1.0) st.segregation = 1.0 - (1.0 - *st.nn_same_fraction) / (1.0 - expected);
  return st;
}

}  // namespace sylva::ecosystem
