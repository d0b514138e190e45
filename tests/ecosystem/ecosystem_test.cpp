// Tests of the ecosystem simulation: the plant model's formulas, the collision rules on
// every pair of the output, emerging clustering, degenerate forests, limits, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include <tbb/global_control.h>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/progress.h"
#include "pipeline/core/rng.h"
#include "pipeline/recipe/estimates.h"
#include "stages/ecosystem/ecosystem.h"
#include "tests/ecosystem/synthetic_species.h"

using namespace sylva;
using namespace sylva::ecosystem;
using namespace sylva::ecosystem::testing;

namespace {

struct Quiet {
  Quiet() {
    Progress::set_enabled(false);
    log::set_level(log::Level::kWarn);
  }
} quiet;

SimulationInput forest(double width, int steps, std::vector<SpeciesModel> species,
                       uint64_t seed = 7) {
  SimulationInput in;
  in.width = width;
  in.params.steps = steps;
  in.species = std::move(species);
  in.seed = seed;
  return in;
}

std::vector<SpeciesModel> three_species(double density = 1.0) {
  return {broadleaf(density), conifer(density), understory(density)};
}

// Every rule of plant_model.h for every pair (O(n²): small forests only).
void expect_rules_hold(const SimulationInput& in, const std::vector<PlantRecord>& plants) {
  for (size_t i = 0; i < plants.size(); ++i) {
    const PlantRecord& p = plants[i];
    EXPECT_TRUE(std::isfinite(p.viability));
    EXPECT_GE(p.viability, 0.0);
    EXPECT_LE(p.viability, 1.0);
    EXPECT_GE(p.state.x, -in.width / 2);
    EXPECT_LT(p.state.x, in.width / 2);
    EXPECT_GE(p.state.z, -in.width / 2);
    EXPECT_LT(p.state.z, in.width / 2);
    for (size_t j = i + 1; j < plants.size(); ++j) {
      const PlantRecord& q = plants[j];
      double dx = p.state.x - q.state.x, dz = p.state.z - q.state.z;
      double d2 = dx * dx + dz * dz;
      double d = std::sqrt(d2);
      ASSERT_GE(d, p.mask.trunk_radius + q.mask.trunk_radius)
          << "trunks of " << p.state.id << " and " << q.state.id << " intersect";
      ASSERT_GE(d, p.mask.stem_zone() + q.mask.stem_zone()) << p.state.id << " " << q.state.id;
      if (q.mask.height > p.mask.canopy_bottom && p.mask.canopy_top > 0) {
        ASSERT_GE(d, p.mask.canopy_radius + q.mask.trunk_radius)
            << q.state.id << " grows into the canopy of " << p.state.id;
      }
      if (p.mask.height > q.mask.canopy_bottom && q.mask.canopy_top > 0) {
        ASSERT_GE(d, q.mask.canopy_radius + p.mask.trunk_radius)
            << p.state.id << " grows into the canopy of " << q.state.id;
      }
      ASSERT_FALSE(collides(p.mask, q.mask, d2, in.params.canopy_spacing));
    }
  }
}

}  // namespace

// ---- plant model ---------------------------------------------------------------------

TEST(ecosystem_model, mask_interpolates_the_sizes_table) {
  SpeciesModel s = broadleaf();  // 5 stages, scale factors 0.7 … 1.1
  const auto& rows = s.sizes.stages;
  Mask m0 = mask_at(s, 0.0);
  EXPECT_DOUBLE_EQ(m0.canopy_radius, 0.7 * rows[0].canopy_radius);
  EXPECT_DOUBLE_EQ(m0.trunk_radius, 0.7 * rows[0].trunk_radius);
  Mask m1 = mask_at(s, 1.0);
  EXPECT_DOUBLE_EQ(m1.canopy_top, 1.1 * rows[4].canopy_top);
  EXPECT_DOUBLE_EQ(m1.height, 1.1 * rows[4].height);
  Mask mh = mask_at(s, 0.5);  // c = 2 exactly: row 2 at scale 0.9
  EXPECT_DOUBLE_EQ(mh.canopy_bottom, 0.9 * rows[2].canopy_bottom);
  Mask mq = mask_at(s, 0.625);  // c = 2.5: halfway between rows 2 and 3, scale 0.95
  EXPECT_NEAR(mq.canopy_radius, 0.95 * 0.5 * (rows[2].canopy_radius + rows[3].canopy_radius),
              1e-12);
  // One growth stage only: still defined.
  SpeciesModel one = make_species("one", 4, 4, {{0.1, 0.1}, {2, 2}, {1, 1}, {5, 5}});
  EXPECT_DOUBLE_EQ(mask_at(one, 0.3).canopy_radius, (0.7 + 0.3 * 0.4) * 2.0);
  EXPECT_DOUBLE_EQ(normalised_age(300, 200), 1.0);
  EXPECT_DOUBLE_EQ(normalised_age(50, 200), 0.25);
}

TEST(ecosystem_model, instance_choice_covers_exactly_min_to_max_iterations) {
  SpeciesGrowth g;
  g.min_iterations = 5, g.max_iterations = 9, g.min_scale_factor = 0.7, g.max_scale_factor = 1.1;
  InstanceChoice c0 = instance_choice(g, 0.0);
  EXPECT_EQ(c0.growth_stage, 0);
  EXPECT_EQ(c0.iterations, 5);
  EXPECT_DOUBLE_EQ(c0.scale, 0.7);
  InstanceChoice c1 = instance_choice(g, 1.0);  // the reference gave i_max + 1 here
  EXPECT_EQ(c1.iterations, 9);
  EXPECT_EQ(c1.growth_stage, 4);
  EXPECT_DOUBLE_EQ(c1.scale, 1.1);
  InstanceChoice c = instance_choice(g, 0.5);  // t = 2.5
  EXPECT_EQ(c.iterations, 7);
  EXPECT_DOUBLE_EQ(c.scale, 0.9);
  for (int k = 0; k <= 1000; ++k) {
    InstanceChoice ck = instance_choice(g, k / 1000.0);
    EXPECT_GE(ck.iterations, 5);
    EXPECT_LE(ck.iterations, 9);
    EXPECT_GE(ck.scale, 0.7);
    EXPECT_LE(ck.scale, 1.1);
  }
}

TEST(ecosystem_model, viability_is_finite_for_one_species_and_equal_radii) {
  EcosystemParams p;
  ViabilityContext ctx;
  ctx.species_area = {100.0};
  ctx.total_area = 100.0;
  ctx.species_alive = 1;
  ctx.r_min = ctx.r_max = ctx.r_avg = 3.0;  // all radii equal: the reference's 0/0
  for (double a : {0.0, 0.35, 0.7, 0.9, 1.0}) {
    double v = viability(p, ctx, 0, a, 3.0);
    ASSERT_TRUE(std::isfinite(v));
    double v_a = a < 0.7 ? a / 0.7 : (1 - a) / 0.3;
    // One species: no abundance penalty; equal radii: the average radius viability.
    EXPECT_NEAR(v, 0.3 * 0.4 + 0.7 * v_a, 1e-12);
  }
  // Age still matters in a single-species forest (the reference's v_s was 0).
  EXPECT_GT(viability(p, ctx, 0, 0.7, 3.0), viability(p, ctx, 0, 0.1, 3.0));
}

TEST(ecosystem_model, viability_feedbacks) {
  EcosystemParams p;
  ViabilityContext ctx;
  ctx.species_area = {300.0, 100.0};
  ctx.total_area = 400.0;
  ctx.species_alive = 2;
  ctx.r_min = 1, ctx.r_max = 5, ctx.r_avg = 2;
  // Negative feedback on abundance: the rarer species is more viable at equal age/radius.
  EXPECT_LT(viability(p, ctx, 0, 0.5, 3), viability(p, ctx, 1, 0.5, 3));
  // Positive feedback on radius.
  EXPECT_LT(viability(p, ctx, 0, 0.5, 1.5), viability(p, ctx, 0, 0.5, 4.5));
  // The reference's formula where it is defined: v_r at r̃ = 1 is 1, at r_min it is p.
  double v_a = 0.5 / 0.7, v_s = 0.25 * v_a;
  EXPECT_NEAR(viability(p, ctx, 0, 0.5, 5), 0.3 * 1.0 + 0.7 * v_s, 1e-12);
  EXPECT_NEAR(viability(p, ctx, 0, 0.5, 1), 0.3 * 0.4 + 0.7 * v_s, 1e-12);
}

TEST(ecosystem_model, collision_rules) {
  Mask big{0.4, 5.0, 5.0, 20.0, 20.0};   // trunk r, canopy r, canopy [5, 20], height 20
  Mask small{0.05, 1.0, 0.5, 3.0, 3.0};  // a sapling 3 m tall
  double zones = big.stem_zone() + small.stem_zone();  // 2.7 + 0.525
  // Under the big canopy, outside the stem zones: tolerated.
  EXPECT_FALSE(collides(big, small, 4.0 * 4.0, 0.0));
  EXPECT_FALSE(collides(small, big, 4.0 * 4.0, 0.0));
  // Inside the stem zones: trunk–trunk collision.
  EXPECT_TRUE(collides(big, small, (zones - 0.01) * (zones - 0.01), 0.0));
  // The same tree reaching into the big canopy (top above its bottom): canopy–trunk.
  Mask tall = small;
  tall.height = tall.canopy_top = 6.0;
  EXPECT_TRUE(collides(big, tall, 4.0 * 4.0, 0.0));
  EXPECT_FALSE(collides(big, tall, 5.5 * 5.5, 0.0));  // its stem is outside the canopy
  // Canopy–canopy: tolerated by default, a collision with canopy_spacing at equal heights.
  Mask a{0.2, 3.0, 4.0, 12.0, 12.0}, b{0.2, 3.0, 4.0, 12.0, 12.0};
  EXPECT_FALSE(collides(a, b, 4.0 * 4.0, 0.0));
  EXPECT_TRUE(collides(a, b, 4.0 * 4.0, 0.8));
  Mask low{0.1, 3.0, 0.5, 3.5, 3.5};  // below a's canopy: no canopy-height overlap
  EXPECT_FALSE(collides(a, low, 4.0 * 4.0, 0.8));
  EXPECT_TRUE(collides_strict(a, b, 4.0 * 4.0, 0.0));
  // The interaction bound covers every rule.
  double bound = interaction_bound(0.4, 5.0, true, 0.0);
  EXPECT_FALSE(collides_strict(big, big, bound * bound, 0.0));
}

// ---- simulation ----------------------------------------------------------------------

TEST(ecosystem_simulation, rules_hold_for_every_pair_of_the_output) {
  SimulationInput in = forest(80, 200, three_species());
  SimulationResult res = simulate(in);
  Outputs o = summarise(in, res);
  ASSERT_GT(o.initial.size(), 50u);
  ASSERT_GT(o.final.size(), 50u);
  expect_rules_hold(in, o.initial);
  expect_rules_hold(in, o.final);
  // With canopy–canopy spacing on, that rule holds too.
  in.params.canopy_spacing = 0.7;
  in.params.steps = 60;
  SimulationResult r2 = simulate(in);
  expect_rules_hold(in, describe_plants(in, r2.final));
  // Ids are unique and sorted; population bookkeeping adds up.
  for (size_t i = 1; i < res.final.size(); ++i) EXPECT_LT(res.final[i - 1].id, res.final[i].id);
  int64_t placed = 0;
  for (const auto& p : res.placement) placed += p.placed_strict + p.placed_relaxed;
  EXPECT_EQ(placed, static_cast<int64_t>(res.initial.size()));
  EXPECT_EQ(static_cast<int64_t>(res.initial.size()) + res.seeds_created - res.deaths_collision -
                res.deaths_age - res.final_pass_removed,
            static_cast<int64_t>(res.final.size()));
  ASSERT_EQ(res.population.size(), 201u);
}

TEST(ecosystem_simulation, young_trees_live_under_old_canopies) {
  SimulationInput in = forest(80, 400, three_species());
  Outputs o = summarise(in, simulate(in));
  int under = 0;
  for (const PlantRecord& p : o.final)
    for (const PlantRecord& q : o.final) {
      if (q.mask.height >= p.mask.canopy_bottom) continue;
      double d = std::hypot(p.state.x - q.state.x, p.state.z - q.state.z);
      if (d < p.mask.canopy_radius && q.state.age < p.state.age) ++under;
    }
  EXPECT_GT(under, 10);
}

TEST(ecosystem_simulation, clustering_emerges_from_a_random_start) {
  SimulationInput in = forest(120, 400, three_species(), 11);
  SimulationResult res = simulate(in);
  Outputs o = summarise(in, res);
  const PatternStats& a = o.initial_pattern;
  const PatternStats& b = o.final_pattern;
  ASSERT_TRUE(a.segregation && b.segregation);
  // Random start: species labels are random, so segregation is near 0.
  EXPECT_LT(std::abs(*a.segregation), 0.15) << *a.nn_same_fraction << " vs " << *a.nn_same_expected;
  // After the simulation, nearest neighbours are of the same species far more often.
  EXPECT_GT(*b.segregation, *a.segregation + 0.15)
      << "initial " << *a.nn_same_fraction << "/" << *a.nn_same_expected << ", final "
      << *b.nn_same_fraction << "/" << *b.nn_same_expected;
  // Per species the pattern aggregates (Clark–Evans ratio falls).
  int aggregated = 0;
  for (size_t s = 0; s < in.species.size(); ++s)
    if (a.species[s].clark_evans && b.species[s].clark_evans &&
        *b.species[s].clark_evans < *a.species[s].clark_evans - 0.1)
      ++aggregated;
  EXPECT_GE(aggregated, 2);
}

TEST(ecosystem_simulation, single_species_forest) {
  SimulationInput in = forest(80, 400, {conifer(1.0)});
  SimulationResult res = simulate(in);
  Outputs o = summarise(in, res);
  ASSERT_GT(o.final.size(), 30u);
  for (const auto& row : res.population) EXPECT_GT(row[0], 0);
  expect_rules_hold(in, o.final);
  int young = 0, old = 0;
  for (const PlantRecord& p : o.final) (p.state.age < 100 ? young : old)++;
  EXPECT_GT(young, 0);
  EXPECT_GT(old, 0);
}

TEST(ecosystem_simulation, zero_density_and_zero_steps) {
  SimulationInput empty = forest(50, 100, {broadleaf(0.0)});
  SimulationResult r = simulate(empty);
  EXPECT_TRUE(r.initial.empty());
  EXPECT_TRUE(r.final.empty());
  Outputs o = summarise(empty, r);
  // the version line and the header, no rows; and it reads back as an empty list
  const std::string text = plants_csv(empty, o.final);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2) << text;
  EXPECT_TRUE(parse_plants_csv(text, "plants.csv").empty());
  EXPECT_NE(stats_json(empty, r, o).find("\"segregation\": null"), std::string::npos);
  SimulationInput none = forest(50, 10, {});
  EXPECT_TRUE(simulate(none).final.empty());

  SimulationInput still = forest(60, 0, three_species());
  SimulationResult s = simulate(still);
  ASSERT_FALSE(s.initial.empty());
  ASSERT_EQ(s.initial.size(), s.final.size());
  for (size_t i = 0; i < s.initial.size(); ++i) {
    EXPECT_EQ(s.initial[i].id, s.final[i].id);
    EXPECT_EQ(s.initial[i].x, s.final[i].x);
    EXPECT_EQ(s.initial[i].age, s.final[i].age);
  }
  EXPECT_EQ(s.population.size(), 1u);
}

TEST(ecosystem_simulation, identical_for_one_and_two_threads) {
  SimulationInput in = forest(90, 120, three_species(), 3);
  std::string csv[2], json[2];
  std::vector<uint8_t> map[2];
  for (int t = 0; t < 2; ++t) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(t + 1));
    SimulationResult res = simulate(in);
    Outputs o = summarise(in, res);
    csv[t] = plants_csv(in, o.final);
    json[t] = stats_json(in, res, o);
    map[t] = render_map(in, o.final, 128);
  }
  EXPECT_EQ(csv[0], csv[1]);
  EXPECT_EQ(json[0], json[1]);
  EXPECT_EQ(map[0], map[1]);
  // A different seed gives a different forest.
  in.seed = 4;
  Outputs o = summarise(in, simulate(in));
  EXPECT_NE(plants_csv(in, o.final), csv[0]);
}

// The speculative batches of the initial placement (simulation.cpp) must place exactly as
// one plant after the other: a saturated forest (plants placed by the relaxed test, some
// dropped) where a batch of the whole population conflicts everywhere and has to re-search.
TEST(ecosystem_simulation, placement_batches_place_as_one_plant_after_the_other) {
  SimulationInput in = forest(70, 0, three_species(4.0), 11);
  in.params.placement_tries = 40;
  auto place = [&](int batch) {
    in.placement_batch = batch;
    return simulate(in);
  };
  SimulationResult serial = place(1);
  int64_t relaxed = 0, dropped = 0;
  for (const PlacementReport& r : serial.placement) relaxed += r.placed_relaxed, dropped += r.dropped;
  ASSERT_GT(relaxed, 0);
  ASSERT_GT(dropped, 0);
  for (int batch : {2, 7, 0, 1 << 20}) {
    SimulationResult r = place(batch);
    ASSERT_EQ(r.initial.size(), serial.initial.size()) << "batch " << batch;
    for (size_t i = 0; i < r.initial.size(); ++i) {
      EXPECT_EQ(r.initial[i].id, serial.initial[i].id);
      EXPECT_EQ(r.initial[i].x, serial.initial[i].x);
      EXPECT_EQ(r.initial[i].z, serial.initial[i].z);
    }
    for (size_t s = 0; s < r.placement.size(); ++s) {
      EXPECT_EQ(r.placement[s].placed_strict, serial.placement[s].placed_strict);
      EXPECT_EQ(r.placement[s].placed_relaxed, serial.placement[s].placed_relaxed);
      EXPECT_EQ(r.placement[s].dropped, serial.placement[s].dropped);
    }
  }
}

// The initial placement as simulation.h specifies it, evaluated directly: every try tested
// with collides_strict / collides against every plant placed so far (O(n²·T)), flat ground.
// The simulation's mask-id table, bucket grid, rejection-hint raster and prefetching try
// ring must reproduce it exactly.
struct DirectPlacement {
  std::vector<PlantState> placed;  // by id
  std::vector<PlacementReport> report;
};
DirectPlacement place_directly(const SimulationInput& in) {
  const uint64_t root = derive_key(in.seed, "ecosystem");
  const size_t ns = in.species.size();
  const double half = 0.5 * in.width;
  std::vector<double> densities;
  for (const SpeciesModel& sp : in.species) densities.push_back(sp.ecology.density);
  const std::vector<int64_t> count = estimate_initial_plants(in.params, in.width, densities);
  struct Candidate {
    PlantState state;
    Mask mask;
  };
  std::vector<std::vector<Candidate>> per_species(ns);
  uint32_t id = 0;
  for (size_t s = 0; s < ns; ++s) {
    const SpeciesModel& sp = in.species[s];
    for (int64_t k = 0; k < count[s]; ++k) {
      RandomStream rs(root, {1, s, static_cast<uint64_t>(k)});
      Candidate c;
      c.state.id = id++;
      c.state.species = static_cast<int32_t>(s);
      c.state.age = static_cast<int32_t>(rs.uniform_int(0, sp.ecology.max_age - 1));
      c.mask = mask_at(sp, normalised_age(c.state.age, sp.ecology.max_age));
      per_species[s].push_back(c);
    }
    std::stable_sort(per_species[s].begin(), per_species[s].end(),
                     [](const Candidate& a, const Candidate& b) {
                       return a.mask.canopy_radius > b.mask.canopy_radius;
                     });
  }
  DirectPlacement out;
  out.report.assign(ns, {});
  std::vector<Mask> masks;
  for (size_t k = 0;; ++k) {
    bool any = false;
    for (size_t s = 0; s < ns; ++s) {
      if (k >= per_species[s].size()) continue;
      any = true;
      const Candidate& c = per_species[s][k];
      RandomStream rs(root, {2, c.state.id});
      bool found = false;
      for (int pass = 0; pass < 2 && !found; ++pass)
        for (int t = 0; t < in.params.placement_tries && !found; ++t) {
          double x = rs.uniform(-half, half), z = rs.uniform(-half, half);
          bool clear = true;
          for (size_t i = 0; i < out.placed.size() && clear; ++i) {
            double dx = x - out.placed[i].x, dz = z - out.placed[i].z, d2 = dx * dx + dz * dz;
            clear = pass == 0 ? !collides_strict(c.mask, masks[i], d2, in.params.canopy_spacing)
                              : !collides(c.mask, masks[i], d2, in.params.canopy_spacing);
          }
          if (!clear) continue;
          PlantState p = c.state;
          p.x = x, p.z = z;
          out.placed.push_back(p);
          masks.push_back(c.mask);
          (pass == 0 ? out.report[s].placed_strict : out.report[s].placed_relaxed)++;
          found = true;
        }
      if (!found) out.report[s].dropped++;
    }
    if (!any) break;
  }
  std::sort(out.placed.begin(), out.placed.end(),
            [](const PlantState& a, const PlantState& b) { return a.id < b.id; });
  return out;
}

void expect_placed_directly(const SimulationInput& in, const std::string& what) {
  DirectPlacement d = place_directly(in);
  int64_t relaxed = 0, dropped = 0;
  for (const PlacementReport& r : d.report) relaxed += r.placed_relaxed, dropped += r.dropped;
  ASSERT_GT(relaxed, 0) << what << ": the forest must be saturated to test both passes";
  ASSERT_GT(dropped, 0) << what;
  for (int batch : {1, 0}) {
    SimulationInput b = in;
    b.placement_batch = batch;
    SimulationResult r = simulate(b);
    ASSERT_EQ(r.initial.size(), d.placed.size()) << what << ", batch " << batch;
    for (size_t i = 0; i < d.placed.size(); ++i) {
      EXPECT_EQ(r.initial[i].id, d.placed[i].id) << what;
      EXPECT_EQ(r.initial[i].age, d.placed[i].age) << what;
      EXPECT_EQ(r.initial[i].x, d.placed[i].x) << what;
      EXPECT_EQ(r.initial[i].z, d.placed[i].z) << what;
    }
    for (size_t s = 0; s < d.report.size(); ++s) {
      EXPECT_EQ(r.placement[s].placed_strict, d.report[s].placed_strict) << what;
      EXPECT_EQ(r.placement[s].placed_relaxed, d.report[s].placed_relaxed) << what;
      EXPECT_EQ(r.placement[s].dropped, d.report[s].dropped) << what;
    }
  }
}

TEST(ecosystem_simulation, placement_equals_the_direct_greedy_placement) {
  SimulationInput in = forest(70, 0, three_species(4.0), 11);
  in.params.placement_tries = 40;
  expect_placed_directly(in, "three species");
  // The canopy–canopy rule enters the distance table.
  in.params.canopy_spacing = 0.7;
  expect_placed_directly(in, "canopy_spacing 0.7");
  // More (species, age) masks than the table holds (simulation.cpp: PlacementTable), so
  // the distances are computed per test; and a width that is no multiple of the buckets.
  in.params.canopy_spacing = 0;
  in.width = 61.3;
  for (SpeciesModel& sp : in.species) sp.ecology.max_age = 1000;
  expect_placed_directly(in, "3000 masks");
}

// A known height range lets acceptable() skip the lookup only when the elevation window
// holds the whole range: the forest is the same with and without the range.
TEST(ecosystem_simulation, ground_height_range_changes_nothing) {
  for (double max_elevation : {0.0, 1e6}) {
    SimulationInput in = forest(60, 60, {broadleaf(), conifer()}, 5);
    in.ground.height = [](double x, double) { return x; };
    in.species[0].ecology.max_elevation = max_elevation;
    std::string csv[2];
    for (int known = 0; known < 2; ++known) {
      if (known) in.ground.min_height = -30, in.ground.max_height = 30;
      Outputs o = summarise(in, simulate(in));
      csv[known] = plants_csv(in, o.final);
      if (max_elevation == 0.0)
        for (const PlantRecord& p : o.final) {
          if (p.state.species == 0) { EXPECT_LE(p.state.x, 0.0); }
        }
    }
    EXPECT_EQ(csv[0], csv[1]) << "max_elevation " << max_elevation;
  }
}

TEST(ecosystem_simulation, population_limit_names_the_parameter) {
  SimulationInput in = forest(100, 100, three_species());
  in.params.max_plants = 150;  // the initial population is 3 × ⌊100²·0.02·1/3⌋ = 198
  try {
    simulate(in);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_NE(std::string(e.what()).find("ecosystem.max_plants"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("initial"), std::string::npos);
  }
  in.params.max_plants = 250;  // fits initially; the first seeding event passes it
  try {
    simulate(in);
    FAIL();
  } catch (const LimitError& e) {
    EXPECT_NE(std::string(e.what()).find("seeding"), std::string::npos) << e.what();
  }
}

TEST(ecosystem_simulation, terrain_preferences) {
  // Ground rising along +x at 45°: heights −w/2 … w/2.
  SimulationInput in = forest(60, 100, {broadleaf(), conifer()});
  in.ground.height = [](double x, double) { return x; };
  in.ground.slope_degrees = [](double, double) { return 45.0; };
  in.species[0].ecology.max_elevation = 0.0;  // broadleaf only in the lower half
  in.species[1].ecology.min_elevation = 10.0;  // conifer only high up
  Outputs o = summarise(in, simulate(in));
  int n[2] = {0, 0};
  for (const PlantRecord& p : o.final) {
    ++n[p.state.species];
    EXPECT_DOUBLE_EQ(p.y, p.state.x);
    if (p.state.species == 0) EXPECT_LE(p.state.x, 0.0);
    else EXPECT_GE(p.state.x, 10.0);
  }
  EXPECT_GT(n[0], 0);
  EXPECT_GT(n[1], 0);
  in.species[0].ecology.max_slope = 30.0;  // too steep everywhere for broadleaf
  SimulationResult r = simulate(in);
  EXPECT_EQ(r.placement[0].placed_strict + r.placement[0].placed_relaxed, 0);
  EXPECT_EQ(r.placement[0].dropped, r.placement[0].requested);
  for (const PlantState& p : r.final) EXPECT_EQ(p.species, 1);
}

// ---- statistics ----------------------------------------------------------------------

TEST(ecosystem_statistics, nearest_neighbours_match_brute_force) {
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> u(-50, 50);
  std::vector<double> x(700), z(700);
  for (size_t i = 0; i < x.size(); ++i) x[i] = u(g), z[i] = u(g);
  x[10] = x[11], z[10] = z[11];  // a duplicate point
  auto nn = nearest_neighbours(x, z, 100);
  for (size_t i = 0; i < x.size(); ++i) {
    double best = 1e300;
    for (size_t j = 0; j < x.size(); ++j)
      if (j != i) best = std::min(best, std::hypot(x[i] - x[j], z[i] - z[j]));
    ASSERT_NEAR(nn[i].distance, best, 1e-12) << i;
    ASSERT_NE(nn[i].index, i);
  }
}

TEST(ecosystem_statistics, clark_evans_separates_random_and_clustered_patterns) {
  std::mt19937_64 g(9);
  std::uniform_real_distribution<double> u(-100, 100);
  std::normal_distribution<double> nd(0, 2.0);
  std::vector<PlantState> random, clustered;
  for (uint32_t i = 0; i < 3000; ++i) random.push_back({i, static_cast<int32_t>(i % 2), 0, u(g), u(g)});
  for (uint32_t c = 0; c < 60; ++c) {
    double cx = u(g) * 0.9, cz = u(g) * 0.9;
    for (uint32_t k = 0; k < 50; ++k)
      clustered.push_back({c * 50 + k, static_cast<int32_t>(c % 2), 0,
                           std::clamp(cx + nd(g), -99.9, 99.9), std::clamp(cz + nd(g), -99.9, 99.9)});
  }
  PatternStats r = pattern_stats(random, 2, 200), c = pattern_stats(clustered, 2, 200);
  EXPECT_NEAR(*r.clark_evans_all, 1.0, 0.06);
  EXPECT_NEAR(*r.segregation, 0.0, 0.06);
  EXPECT_LT(*c.clark_evans_all, 0.5);
  EXPECT_GT(*c.segregation, 0.8);
  EXPECT_NEAR(*r.nn_same_expected, 0.5, 0.01);
}
