#pragma once
// The competition simulation (Beneš 2002; the seed paper §"Ecosystem Simulation"; the
// reference's step order and numbers, forestgenerator.md §5), in O(n) per step.
//
// Initial placement: per species ⌊w²·d₀·ρ/n_species⌋ plants with ages U{0..a_M−1}; each
// species' plants sorted by canopy radius (largest first), the species interleaved
// round-robin, then placed greedily at uniform positions in [−w/2, w/2)²: up to T tries with
// the strict canopy test (collides_strict), then up to T tries with the simulation test
// (collides); a plant that fits neither is dropped and counted.
//
// Step i = 0 … N−1:
//   1. if i > 0 and i mod N_Y = 0, every plant seeds: ⌊π(R_s² − (2r_t)²)·d₀·ρ⌋ seeds at
//      angle U[0, 2π) and distance U[2r_t, R_s) (R_s = r_c·seed_radius_multiplier), age 0;
//      seeds outside the square or against the species' terrain preferences are discarded;
//   2. per-step viability context (ViabilityContext), viability of every plant;
//   3. colliding pairs (plant_model.h rules) are found with a uniform grid whose cell is at
//      least the largest interaction distance (3×3 neighbourhood, forward half-stencil),
//      in parallel over grid rows; then resolved serially in the reference's order: pairs
//      sorted by (lower id, higher id), a pair with an already removed member skipped, the
//      less viable plant removed, on equal viability the younger one (higher id);
//   4. plants of age ≥ a_M die;
//   5. every plant ages by one step.
// After step N−1 a final collision pass (step 3 with the final ages) makes every pair of
// the output satisfy the rules; the reference let the last ageing step break them.
//
// Determinism: plant ids are assigned in a fixed order (initial plants by species then
// index; seeds by parent id then seed index, numbered after the plants alive), every
// random draw comes from RandomStream(seed, {purpose, stable ids}), sums are serial, and
// the conflict order is a sort by id, so results are identical for any thread count.

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "pipeline/recipe/ecosystem_params.h"
#include "stages/ecosystem/plant_model.h"

namespace sylva::ecosystem {

// The ground under the forest. Empty functions mean flat ground at y = 0.
struct Ground {
  std::function<double(double x, double z)> height;         // m
  std::function<double(double x, double z)> slope_degrees;  // 0 = horizontal
  // Bounds of height() over the square, when known (a heightfield's sample range: its
  // interpolants are convex combinations of samples). A species whose elevation window
  // holds [min_height, max_height] with a margin accepts every position without a lookup,
  // which on a large heightmap is a cache miss per try (half the run time at 1 km²).
  double min_height = -std::numeric_limits<double>::infinity();
  double max_height = std::numeric_limits<double>::infinity();
  bool flat() const { return !height; }
};

struct SimulationInput {
  EcosystemParams params;
  std::vector<SpeciesModel> species;
  double width = 100;  // w: side of the square, centred at the origin (m)
  uint64_t seed = 1;
  Ground ground;
  // Candidates per speculative batch of the initial placement (0 = the default, 64). The
  // result does not depend on it (tests compare 1, i.e. one plant after the other, with
  // the default); it only trades re-searches against parallel overhead.
  int placement_batch = 0;
};

struct PlantState {
  uint32_t id = 0;  // stable, < 2^30
  int32_t species = 0;
  int32_t age = 0;  // simulation steps
  double x = 0, z = 0;
};

struct PlacementReport {
  int64_t requested = 0;
  int64_t placed_strict = 0;   // fitted the strict canopy test
  int64_t placed_relaxed = 0;  // fitted only the simulation test
  int64_t dropped = 0;
};

struct SimulationResult {
  std::vector<PlantState> initial;  // after placement, by id
  std::vector<PlantState> final;    // after N steps and the final pass, by id
  std::vector<PlacementReport> placement;            // per species
  std::vector<std::vector<int64_t>> population;      // [k][species]: k = 0 initial, k = after step k
  int64_t seeds_created = 0;
  int64_t seeds_discarded = 0;      // outside the square or against terrain preferences
  int64_t deaths_collision = 0;
  int64_t deaths_age = 0;
  int64_t final_pass_removed = 0;
  std::vector<double> step_seconds;   // wall time of each step
  std::vector<int64_t> step_plants;   // plants during each step's collision phase
};

// Throws LimitError (naming ecosystem.max_plants) when the initial population or the
// population after a seeding event would exceed params.max_plants.
SimulationResult simulate(const SimulationInput& in);

// Everything the outputs need about a plant, computed from its state.
struct PlantRecord {
  PlantState state;
  double y = 0;          // terrain height at (x, z)
  Mask mask;
  double viability = 0;
  InstanceChoice instance;
  int variant = 0;
  double yaw = 0;        // radians about +y, [0, 2π)
};

// Masks, viability (with this population's context), terrain height, growth stage, variant
// and yaw (from the plant's own stream) for each plant, in the same order. Parallel.
std::vector<PlantRecord> describe_plants(const SimulationInput& in,
                                         const std::vector<PlantState>& plants);

// The per-step global context for a population with these masks.
ViabilityContext viability_context(size_t species_count, const std::vector<PlantState>& plants,
                                   const std::vector<Mask>& masks);

}  // namespace sylva::ecosystem
