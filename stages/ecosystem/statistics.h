#pragma once
// Spatial statistics of a plant pattern, to show the clustering the simulation produces
// (the seed paper's figure: species clusters emerging from a random start).
//
// - Clark–Evans aggregation ratio per species (Clark & Evans 1954) with Donnelly's (1978)
//   edge correction: R = mean nearest-neighbour distance / E, E = ½√(A/n) +
//   (0.0514 + 0.041/√n)·P/n over the square (area A = w², perimeter P = 4w). R ≈ 1 for a
//   random (Poisson) pattern, R < 1 aggregated, R > 1 regular.
// - Nearest-neighbour same-species fraction: the share of plants whose nearest neighbour
//   (any species) is of their own species, against its expectation under random labelling
//   Σ n_s(n_s − 1) / (n(n − 1)); Pielou's segregation S = 1 − (observed mixed pairs) /
//   (expected mixed pairs), 0 for random labelling, → 1 for fully segregated species.
// Nearest neighbours come from a uniform grid searched ring by ring (O(n) on average);
// ties are broken by index, so the numbers are deterministic.

#include <cstdint>
#include <optional>
#include <vector>

#include "stages/ecosystem/simulation.h"

namespace sylva::ecosystem {

struct SpeciesPattern {
  int64_t count = 0;
  std::optional<double> mean_nn_distance;  // same species; none for fewer than 2 plants
  std::optional<double> clark_evans;       // same species
};

struct PatternStats {
  int64_t count = 0;
  std::vector<SpeciesPattern> species;
  std::optional<double> clark_evans_all;      // all plants as one pattern
  std::optional<double> nn_same_fraction;     // observed
  std::optional<double> nn_same_expected;     // under random labelling
  std::optional<double> segregation;          // Pielou's S
};

PatternStats pattern_stats(const std::vector<PlantState>& plants, size_t species_count,
                           double width);

// For each point, the index of its nearest other point and the distance (index = self and
// distance = +inf when there is no other point). Exposed for tests.
struct Neighbour {
  uint32_t index = 0;
  double distance = 0;
};
std::vector<Neighbour> nearest_neighbours(const std::vector<double>& x,
                                          const std::vector<double>& z, double width);

}  // namespace sylva::ecosystem
