#pragma once
// Recipe section `ecosystem`: the competition simulation of sylva-ecosystem (Beneš 2002
// as used by the seed paper). Units: simulation steps, metres, plants per m².
// Defaults are the reference implementation's (forestgenerator.md §2.2, §5).

#include <cstdint>

#include "pipeline/core/params.h"

namespace sylva {

// Default population limit, the bound of the stage's memory: measured ≈ 310 B of peak RSS
// per plant of the peak population (state, masks, grid, colliding pairs; ecosystem_region_bench
// at 16 km²), so 16 M plants ≈ 5 GiB, within the 8 GiB a region's stage may use on a 24 GiB
// machine. The default species make 10 k initial plants per km² and peak at ≈ 45 k per km² in
// the collision phase after a seeding event (seeds included): a 100 km² region peaks at
// ≈ 4.5 M; above ≈ 350 km² it needs a higher limit (--set ecosystem.max_plants=N, ≈ 310 B
// each); the stage stops with exit code 4 naming the key, before writing anything.
inline constexpr int64_t kDefaultMaxPlants = 16'000'000;

struct EcosystemParams {
  int steps = 400;                        // N: simulation steps
  int year_length = 20;                   // N_Y: steps per year; plants seed once a year
  double age_threshold = 0.7;             // a_T: normalised age of peak viability
  double radius_weight = 0.3;             // w_r: weight of the radius term in the viability
  double small_radius_viability = 0.4;    // p: radius viability of the smallest plant
  double average_radius_viability = 0.4;  // m: radius viability of an average-sized plant
  double base_density = 0.02;             // d₀: plants per m² per unit ρ (initial and seeding)
  int placement_tries = 5000;             // random positions tried per initial plant and test
  double canopy_spacing = 0.0;            // canopy–canopy rule factor (0 = tolerated, reference)
  int64_t max_plants = kDefaultMaxPlants; // population limit (exit code 4 beyond it)
  int map_size = 1024;                    // side of map.png / map_initial.png in pixels

  template <class V> void visit(V& v) {
    v.field("steps", steps, "N: simulation steps (0 = initial placement only)",
            params::between(0, 1e7));
    v.field("year_length", year_length,
            "N_Y: steps per year; every plant seeds at each step i > 0 with i mod N_Y = 0",
            params::between(1, 1e7));
    v.field("age_threshold", age_threshold,
            "a_T: normalised age at which the age viability peaks",
            params::between(0, 1, /*lo_open=*/true, /*hi_open=*/true));
    v.field("radius_weight", radius_weight,
            "w_r: viability = w_r·radius term + (1 − w_r)·abundance-weighted age term",
            params::between(0, 1));
    v.field("small_radius_viability", small_radius_viability,
            "p: radius viability of the plant with the smallest canopy", params::between(0, 1));
    v.field("average_radius_viability", average_radius_viability,
            "m: radius viability of a plant with the average canopy radius",
            params::between(0, 1));
    v.field("base_density", base_density,
            "d₀: plants per m² per unit species density, for the initial count "
            "⌊w²·d₀·ρ/n_species⌋ and the seeds per ring ⌊ring area·d₀·ρ⌋",
            params::at_least(0));
    v.field("placement_tries", placement_tries,
            "random positions tried per initial plant, first with the strict canopy test, "
            "then as many with the simulation test; a plant that fits neither is dropped "
            "(counted in stats.json)",
            params::between(1, 1e7));
    v.field("canopy_spacing", canopy_spacing,
            "canopy–canopy rule: plants whose canopy height ranges overlap collide when closer "
            "than this × the sum of their canopy radii (0 = canopies may interpenetrate, as in "
            "the reference)",
            params::between(0, 1));
    v.field("max_plants", max_plants,
            "largest population (initial, or after a seeding event); beyond it the stage stops "
            "with exit code 4 and writes nothing",
            params::between(1, 1e9));
    v.field("map_size", map_size, "side of the top-down maps in pixels",
            params::between(16, 16384));
  }
};

}  // namespace sylva
