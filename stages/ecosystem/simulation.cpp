#include "stages/ecosystem/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/progress.h"
#include "pipeline/core/rng.h"
#include "pipeline/recipe/estimates.h"

namespace sylva::ecosystem {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr uint32_t kMaxPlantId = 1u << 30;  // the renderer's instance-id space for trees
constexpr int kMaxCellsPerSide = 1024;
constexpr size_t kGrain = 2048;

// Stream purposes (the first id of every RandomStream of this stage).
enum Purpose : uint64_t { kAgeStream = 1, kPlaceStream = 2, kSeedStream = 3, kInstanceStream = 4 };

uint64_t root_key(uint64_t seed) { return derive_key(seed, "ecosystem"); }

[[noreturn]] void population_limit(int64_t wanted, int64_t limit, const std::string& when) {
  throw LimitError("the " + when + " population would be " + std::to_string(wanted) +
                   " plants, more than ecosystem.max_plants = " + std::to_string(limit) +
                   "; raise it with --set ecosystem.max_plants=N or lower the species densities");
}

bool inside(double half, double x, double z) {
  return x >= -half && x < half && z >= -half && z < half;
}

// Whether every height of the ground lies in the species' elevation window, so that the
// per-position test cannot fail. The margin covers the rounding of an interpolant that
// may land an ulp outside its samples' range.
bool elevation_always_ok(const Ground& g, const SpeciesEcology& e) {
  double lo = g.flat() ? 0.0 : g.min_height, hi = g.flat() ? 0.0 : g.max_height;
  if (!(std::isfinite(lo) && std::isfinite(hi))) return false;
  double margin = 1e-9 * std::max({1.0, std::abs(lo), std::abs(hi)});
  return e.min_elevation < lo - margin && hi + margin < e.max_elevation;
}

// Whether a plant of species `s` may grow at (x, z): the terrain preferences.
bool acceptable(const SimulationInput& in, const SpeciesModel& s, double x, double z) {
  const auto& e = s.ecology;
  if (!elevation_always_ok(in.ground, e)) {
    double h = in.ground.flat() ? 0.0 : in.ground.height(x, z);
    if (h < e.min_elevation || h > e.max_elevation) return false;
  }
  if (e.max_slope < 90.0) {
    double slope = in.ground.flat() || !in.ground.slope_degrees ? 0.0 : in.ground.slope_degrees(x, z);
    if (slope > e.max_slope) return false;
  }
  return true;
}

// ---- uniform grid over the square, rebuilt by counting sort ------------------------
class CellGrid {
 public:
  void build(double width, double min_cell, const std::vector<PlantState>& plants) {
    half_ = 0.5 * width;
    double cell = std::max(min_cell, width / kMaxCellsPerSide);
    n_ = std::max(1, static_cast<int>(std::floor(width / cell)));
    cell_ = width / n_;  // >= min_cell
    size_t cells = static_cast<size_t>(n_) * static_cast<size_t>(n_);
    start_.assign(cells + 1, 0);
    cell_of_.resize(plants.size());
    for (size_t i = 0; i < plants.size(); ++i) {
      uint32_t c = cell_index(plants[i].x, plants[i].z);
      cell_of_[i] = c;
      ++start_[c + 1];
    }
    for (size_t c = 0; c < cells; ++c) start_[c + 1] += start_[c];
    items_.resize(plants.size());
    fill_.assign(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < plants.size(); ++i) items_[fill_[cell_of_[i]]++] = static_cast<uint32_t>(i);
  }
  int side() const { return n_; }
  int coord(double v) const {
    return std::clamp(static_cast<int>(std::floor((v + half_) / cell_)), 0, n_ - 1);
  }
  uint32_t cell_index(double x, double z) const {
    return static_cast<uint32_t>(coord(z)) * static_cast<uint32_t>(n_) + static_cast<uint32_t>(coord(x));
  }
  // Items of cell (cx, cz) are items()[first(cx, cz) … first(cx, cz + 1)) in cell order.
  uint32_t first(int cx, int cz) const { return start_[idx(cx, cz)]; }
  uint32_t last(int cx, int cz) const { return start_[idx(cx, cz) + 1]; }
  const std::vector<uint32_t>& items() const { return items_; }

 private:
  size_t idx(int cx, int cz) const { return static_cast<size_t>(cz) * n_ + cx; }
  double half_ = 0, cell_ = 1;
  int n_ = 1;
  std::vector<uint32_t> start_, items_, cell_of_, fill_;
};

struct CellEntry {
  double x, z;
  Mask mask;
};

// Buffers reused from step to step (no page faults from fresh allocations per step).
struct Workspace {
  std::vector<Mask> masks;
  std::vector<double> viability;
  CellGrid grid;
  std::vector<CellEntry> cells;
  tbb::enumerable_thread_specific<std::vector<uint64_t>> local;
  std::vector<uint64_t> pairs;
  std::vector<uint8_t> removed;
};

void compute_masks(const SimulationInput& in, const std::vector<PlantState>& plants,
                   std::vector<Mask>& masks) {
  masks.resize(plants.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, plants.size(), kGrain), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const SpeciesModel& s = in.species[static_cast<size_t>(plants[i].species)];
      masks[i] = mask_at(s, normalised_age(plants[i].age, s.ecology.max_age));
    }
  });
}

void compute_viabilities(const SimulationInput& in, const std::vector<PlantState>& plants,
                         const std::vector<Mask>& masks, std::vector<double>& v) {
  ViabilityContext ctx = viability_context(in.species.size(), plants, masks);
  v.resize(plants.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, plants.size(), kGrain), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const SpeciesModel& s = in.species[static_cast<size_t>(plants[i].species)];
      v[i] = viability(in.params, ctx, plants[i].species,
                       normalised_age(plants[i].age, s.ecology.max_age), masks[i].canopy_radius);
    }
  });
}

// Colliding pairs as (lower index << 32 | higher index), sorted. Indices are in id order.
void colliding_pairs(const SimulationInput& in, const std::vector<PlantState>& plants,
                     Workspace& ws) {
  const std::vector<Mask>& masks = ws.masks;
  ws.pairs.clear();
  if (plants.size() < 2) return;
  double max_rt = 0, max_rc = 0;
  for (const Mask& m : masks) {
    max_rt = std::max(max_rt, m.trunk_radius);
    max_rc = std::max(max_rc, m.canopy_radius);
  }
  double bound = interaction_bound(max_rt, max_rc, false, in.params.canopy_spacing);
  CellGrid& grid = ws.grid;
  grid.build(in.width, std::max(bound, 1e-6), plants);
  const double sigma = in.params.canopy_spacing;
  const int n = grid.side();
  // Gather positions and masks in cell order, so that the neighbour loops read memory
  // sequentially (plants themselves stay in id order).
  const std::vector<uint32_t>& items = grid.items();
  std::vector<CellEntry>& cells = ws.cells;
  cells.resize(items.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, items.size(), kGrain), [&](const auto& r) {
    for (size_t k = r.begin(); k != r.end(); ++k)
      cells[k] = {plants[items[k]].x, plants[items[k]].z, masks[items[k]]};
  });
  auto& local = ws.local;
  for (auto& v : local) v.clear();
  auto test = [&](uint32_t a, uint32_t b, std::vector<uint64_t>& out) {
    const CellEntry& p = cells[a];
    const CellEntry& q = cells[b];
    double dx = p.x - q.x, dz = p.z - q.z;
    if (collides(p.mask, q.mask, dx * dx + dz * dz, sigma)) {
      uint64_t lo = std::min(items[a], items[b]), hi = std::max(items[a], items[b]);
      out.push_back(lo << 32 | hi);
    }
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 1), [&](const tbb::blocked_range<int>& r) {
    auto& out = local.local();
    for (int cz = r.begin(); cz != r.end(); ++cz)
      for (int cx = 0; cx < n; ++cx) {
        const uint32_t b0 = grid.first(cx, cz), e0 = grid.last(cx, cz);
        for (uint32_t i = b0; i != e0; ++i)
          for (uint32_t j = i + 1; j != e0; ++j) test(i, j, out);
        static constexpr int kForward[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
        for (const auto& o : kForward) {
          int nx = cx + o[0], nz = cz + o[1];
          if (nx < 0 || nx >= n || nz >= n) continue;
          const uint32_t b1 = grid.first(nx, nz), e1 = grid.last(nx, nz);
          for (uint32_t i = b0; i != e0; ++i)
            for (uint32_t j = b1; j != e1; ++j) test(i, j, out);
        }
      }
  });
  std::vector<uint64_t>& pairs = ws.pairs;
  for (auto& v : local) pairs.insert(pairs.end(), v.begin(), v.end());
  tbb::parallel_sort(pairs.begin(), pairs.end());  // keys are unique: the order is fixed
}

// Removes the less viable plant of every colliding pair (reference order). Returns the
// number removed; `plants` stays in id order.
int64_t resolve_collisions(const SimulationInput& in, std::vector<PlantState>& plants,
                           Workspace& ws) {
  compute_masks(in, plants, ws.masks);
  compute_viabilities(in, plants, ws.masks, ws.viability);
  colliding_pairs(in, plants, ws);
  const std::vector<uint64_t>& pairs = ws.pairs;
  const std::vector<double>& v = ws.viability;
  if (pairs.empty()) return 0;
  std::vector<uint8_t>& removed = ws.removed;
  removed.assign(plants.size(), 0);
  for (uint64_t key : pairs) {
    uint32_t lo = static_cast<uint32_t>(key >> 32), hi = static_cast<uint32_t>(key);
    if (removed[lo] || removed[hi]) continue;
    removed[v[lo] < v[hi] ? lo : hi] = 1;  // tie: the younger (higher id) dies
  }
  size_t w = 0;
  for (size_t i = 0; i < plants.size(); ++i)
    if (!removed[i]) plants[w++] = plants[i];
  int64_t gone = static_cast<int64_t>(plants.size() - w);
  plants.resize(w);
  return gone;
}

// ---- initial placement -------------------------------------------------------------
std::vector<PlantState> initial_placement(const SimulationInput& in, uint64_t root,
                                          std::vector<PlacementReport>& report,
                                          uint32_t& next_id) {
  const size_t ns = in.species.size();
  const double w = in.width, half = 0.5 * w;
  report.assign(ns, {});
  // Counts and ages, by (species, index).
  // The recipe validation estimated the same counts with the same function.
  std::vector<double> densities;
  for (const auto& sp : in.species) densities.push_back(sp.ecology.density);
  const std::vector<int64_t> count = estimate_initial_plants(in.params, w, densities);
  int64_t total = 0;
  for (size_t s = 0; s < ns; ++s) {
    total += count[s];
    report[s].requested = count[s];
  }
  if (total > in.params.max_plants) population_limit(total, in.params.max_plants, "initial");
  if (total >= static_cast<int64_t>(kMaxPlantId))
    population_limit(total, kMaxPlantId - 1, "initial");

  struct Candidate {
    PlantState state;
    Mask mask;
  };
  std::vector<std::vector<Candidate>> per_species(ns);
  double max_rt = 0, max_rc = 0;
  uint32_t id = 0;
  for (size_t s = 0; s < ns; ++s) {
    const SpeciesModel& sp = in.species[s];
    per_species[s].resize(static_cast<size_t>(count[s]));
    for (int64_t k = 0; k < count[s]; ++k) {
      RandomStream rs(root, {kAgeStream, s, static_cast<uint64_t>(k)});
      Candidate& c = per_species[s][static_cast<size_t>(k)];
      c.state.id = id++;
      c.state.species = static_cast<int32_t>(s);
      c.state.age = static_cast<int32_t>(rs.uniform_int(0, sp.ecology.max_age - 1));
      c.mask = mask_at(sp, normalised_age(c.state.age, sp.ecology.max_age));
      max_rt = std::max(max_rt, c.mask.trunk_radius);
      max_rc = std::max(max_rc, c.mask.canopy_radius);
    }
    std::stable_sort(per_species[s].begin(), per_species[s].end(),
                     [](const Candidate& a, const Candidate& b) {
                       return a.mask.canopy_radius > b.mask.canopy_radius;
                     });
  }
  next_id = id;
  // Round-robin over species: the largest of each, then the second largest, ...
  std::vector<const Candidate*> order;
  order.reserve(static_cast<size_t>(total));
  for (size_t k = 0;; ++k) {
    bool any = false;
    for (size_t s = 0; s < ns; ++s)
      if (k < per_species[s].size()) order.push_back(&per_species[s][k]), any = true;
    if (!any) break;
  }

  // Greedy placement against a bucket grid of the plants placed so far.
  double bound = std::max(interaction_bound(max_rt, max_rc, true, in.params.canopy_spacing), 1e-6);
  double cell = std::max(bound, w / kMaxCellsPerSide);
  int n = std::max(1, static_cast<int>(std::floor(w / cell)));
  cell = w / n;
  auto coord = [&](double v) {
    return std::clamp(static_cast<int>(std::floor((v + half) / cell)), 0, n - 1);
  };
  // Buckets hold copies of the placed plants' positions and masks: a try reads them
  // sequentially instead of chasing indices (most tries fail in a saturated forest, so this
  // loop is the placement's whole cost).
  struct Placed {
    double x, z;
    Mask mask;
  };
  std::vector<std::vector<Placed>> buckets(static_cast<size_t>(n) * static_cast<size_t>(n));
  std::vector<PlantState> placed;
  placed.reserve(order.size());
  const double sigma = in.params.canopy_spacing;
  auto clear_of = [&](const std::vector<Placed>& bucket, const Mask& m, double x, double z,
                      bool strict) {
    for (const Placed& q : bucket) {
      double dx = x - q.x, dz = z - q.z;
      double d2 = dx * dx + dz * dz;
      if (strict ? collides_strict(m, q.mask, d2, sigma) : collides(m, q.mask, d2, sigma))
        return false;
    }
    return true;
  };
  // fits() is a conjunction over the 3×3 buckets, so its order is free: the own bucket
  // first, whose plants are the nearest and most likely to reject the try.
  auto fits = [&](const Mask& m, double x, double z, bool strict) {
    int cx = coord(x), cz = coord(z);
    if (!clear_of(buckets[static_cast<size_t>(cz) * n + cx], m, x, z, strict)) return false;
    for (int bz = std::max(0, cz - 1); bz <= std::min(n - 1, cz + 1); ++bz)
      for (int bx = std::max(0, cx - 1); bx <= std::min(n - 1, cx + 1); ++bx)
        if ((bx != cx || bz != cz) &&
            !clear_of(buckets[static_cast<size_t>(bz) * n + bx], m, x, z, strict))
          return false;
    return true;
  };
  // The search of one candidate: tries t = 0 … T−1 of pass 0 (strict), then of pass 1
  // (relaxed), drawing (x, z) from the plant's own stream; stops at the first try that
  // fits the plants in the buckets and the terrain preferences.
  const int tries = in.params.placement_tries;
  struct Search {
    RandomStream rs{0};
    int pass = 0, t = 0;
    bool found = false;
    double x = 0, z = 0;
  };
  auto search = [&](const Candidate& c, Search& s) {
    const SpeciesModel& sp = in.species[static_cast<size_t>(c.state.species)];
    s.found = false;
    for (; s.pass < 2; ++s.pass, s.t = 0)
      for (; s.t < tries; ++s.t) {
        double x = s.rs.uniform(-half, half), z = s.rs.uniform(-half, half);
        // Both tests are pure; the cheaper, more often failing one first.
        if (!fits(c.mask, x, z, s.pass == 0) || !acceptable(in, sp, x, z)) continue;
        s.x = x, s.z = z, s.found = true;
        return;
      }
  };
  // Speculative batches, identical to placing one plant after the other: the candidates of
  // a batch search in parallel against the plants placed before the batch (read-only), then
  // are committed in order. A try rejected by that subset is rejected by the full set too
  // (fits() is a conjunction over the placed plants), so the first try that fits the full
  // set is never earlier than the speculative one: the speculative try is re-tested against
  // the buckets as they are at the candidate's turn (which now hold the batch's earlier
  // plants) and, when it no longer fits, the search goes on from the next try, serially.
  // A candidate that fitted nowhere against the subset fits nowhere. The batch size only
  // trades conflicts (re-searches) against parallel overhead.
  const size_t batch = in.placement_batch > 0 ? static_cast<size_t>(in.placement_batch) : 64;
  std::vector<Search> searches;
  for (size_t b0 = 0; b0 < order.size(); b0 += batch) {
    const size_t b1 = std::min(order.size(), b0 + batch);
    searches.assign(b1 - b0, Search{});
    tbb::parallel_for(tbb::blocked_range<size_t>(b0, b1, 1), [&](const auto& r) {
      for (size_t k = r.begin(); k != r.end(); ++k) {
        Search& s = searches[k - b0];
        s.rs = RandomStream(root, {kPlaceStream, order[k]->state.id});
        search(*order[k], s);
      }
    });
    for (size_t k = b0; k < b1; ++k) {
      const Candidate& c = *order[k];
      Search& s = searches[k - b0];
      PlacementReport& rep = report[static_cast<size_t>(c.state.species)];
      if (s.found && k > b0 && !fits(c.mask, s.x, s.z, s.pass == 0)) {
        ++s.t;
        search(c, s);
      }
      if (!s.found) {
        rep.dropped++;
        continue;
      }
      PlantState p = c.state;
      p.x = s.x, p.z = s.z;
      buckets[static_cast<size_t>(coord(s.z)) * n + coord(s.x)].push_back({s.x, s.z, c.mask});
      placed.push_back(p);
      (s.pass == 0 ? rep.placed_strict : rep.placed_relaxed)++;
    }
  }
  std::sort(placed.begin(), placed.end(),
            [](const PlantState& a, const PlantState& b) { return a.id < b.id; });
  return placed;
}

// ---- seeding -----------------------------------------------------------------------
// Seeds of one seeding event, appended in (parent id, seed index) order.
int64_t seed_all(const SimulationInput& in, uint64_t root, int step,
                 std::vector<PlantState>& plants, uint32_t& next_id, int64_t& discarded,
                 Workspace& ws) {
  const double half = 0.5 * in.width;
  compute_masks(in, plants, ws.masks);
  const std::vector<Mask>& masks = ws.masks;
  const size_t n = plants.size();
  // One pass draws every seed of a parent; `emit` receives the accepted ones.
  auto for_each_seed = [&](size_t i, auto&& emit) {
    const PlantState& p = plants[i];
    const SpeciesModel& sp = in.species[static_cast<size_t>(p.species)];
    double inner = 2.0 * masks[i].trunk_radius;
    double outer = masks[i].canopy_radius * sp.ecology.seed_radius_multiplier;
    if (outer <= inner) return int64_t{0};
    double area = kPi * (outer * outer - inner * inner);
    int64_t count = static_cast<int64_t>(std::floor(area * in.params.base_density * sp.ecology.density));
    RandomStream rs(root, {kSeedStream, p.id, static_cast<uint64_t>(step)});
    int64_t rejected = 0;
    for (int64_t k = 0; k < count; ++k) {
      double angle = rs.uniform(0.0, 2.0 * kPi);
      double dist = rs.uniform(inner, outer);
      double x = p.x + dist * std::cos(angle), z = p.z + dist * std::sin(angle);
      if (inside(half, x, z) && acceptable(in, sp, x, z)) emit(x, z);
      else ++rejected;
    }
    return rejected;
  };
  std::vector<int64_t> accepted(n + 1, 0), rejected(n, 0);
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      int64_t a = 0;
      rejected[i] = for_each_seed(i, [&](double, double) { ++a; });
      accepted[i + 1] = a;
    }
  });
  for (size_t i = 0; i < n; ++i) {
    accepted[i + 1] += accepted[i];
    discarded += rejected[i];
  }
  int64_t born = accepted[n];
  int64_t after = static_cast<int64_t>(n) + born;
  if (after > in.params.max_plants)
    population_limit(after, in.params.max_plants, "step " + std::to_string(step) + " seeding");
  if (static_cast<int64_t>(next_id) + born >= static_cast<int64_t>(kMaxPlantId))
    throw LimitError("plant ids would pass 2^30 (the renderer's tree-id space) at step " +
                     std::to_string(step) + "; lower ecosystem.steps or the species densities");
  plants.resize(static_cast<size_t>(after));
  const uint32_t first = next_id;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      int64_t slot = accepted[i];
      int32_t species = plants[i].species;
      for_each_seed(i, [&](double x, double z) {
        PlantState& s = plants[n + static_cast<size_t>(slot)];
        s.id = first + static_cast<uint32_t>(slot);
        s.species = species;
        s.age = 0;
        s.x = x, s.z = z;
        ++slot;
      });
    }
  });
  next_id += static_cast<uint32_t>(born);
  return born;
}

void count_population(size_t ns, const std::vector<PlantState>& plants,
                      std::vector<std::vector<int64_t>>& out) {
  std::vector<int64_t> c(ns, 0);
  for (const PlantState& p : plants) ++c[static_cast<size_t>(p.species)];
  out.push_back(std::move(c));
}

}  // namespace

ViabilityContext viability_context(size_t species_count, const std::vector<PlantState>& plants,
                                   const std::vector<Mask>& masks) {
  ViabilityContext ctx;
  ctx.species_area.assign(species_count, 0.0);
  std::vector<int64_t> alive(species_count, 0);
  double sum_r = 0;
  ctx.r_min = plants.empty() ? 0 : masks[0].canopy_radius;
  ctx.r_max = ctx.r_min;
  for (size_t i = 0; i < plants.size(); ++i) {  // serial: sums independent of threads
    double r = masks[i].canopy_radius;
    size_t s = static_cast<size_t>(plants[i].species);
    ctx.species_area[s] += kPi * r * r;
    ++alive[s];
    sum_r += r;
    ctx.r_min = std::min(ctx.r_min, r);
    ctx.r_max = std::max(ctx.r_max, r);
  }
  for (size_t s = 0; s < species_count; ++s) {
    ctx.total_area += ctx.species_area[s];
    if (alive[s] > 0) ++ctx.species_alive;
  }
  ctx.r_avg = plants.empty() ? 0 : sum_r / static_cast<double>(plants.size());
  return ctx;
}

SimulationResult simulate(const SimulationInput& in) {
  SimulationResult res;
  const uint64_t root = root_key(in.seed);
  const size_t ns = in.species.size();
  uint32_t next_id = 0;
  std::vector<PlantState> plants = initial_placement(in, root, res.placement, next_id);
  res.initial = plants;
  count_population(ns, plants, res.population);
  int64_t dropped = 0, relaxed = 0;
  for (const PlacementReport& r : res.placement) dropped += r.dropped, relaxed += r.placed_relaxed;
  log::info("initial plants: ", plants.size(), " (", relaxed,
            " placed with the simulation test after the strict canopy test failed)");
  if (dropped > 0)
    log::warn(dropped, " initial plant(s) fitted nowhere in 2 × ", in.params.placement_tries,
              " tries and were dropped (ecosystem.placement_tries; the forest is saturated)");

  const int steps = in.params.steps;
  Workspace ws;
  Progress progress("simulating", static_cast<uint64_t>(steps));
  for (int step = 0; step < steps; ++step) {
    auto t0 = std::chrono::steady_clock::now();
    if (step > 0 && step % in.params.year_length == 0)
      res.seeds_created += seed_all(in, root, step, plants, next_id, res.seeds_discarded, ws);
    res.step_plants.push_back(static_cast<int64_t>(plants.size()));
    res.deaths_collision += resolve_collisions(in, plants, ws);
    size_t w = 0;
    for (size_t i = 0; i < plants.size(); ++i) {
      const SpeciesModel& sp = in.species[static_cast<size_t>(plants[i].species)];
      if (plants[i].age >= sp.ecology.max_age) continue;
      plants[w] = plants[i];
      ++plants[w].age;
      ++w;
    }
    res.deaths_age += static_cast<int64_t>(plants.size() - w);
    plants.resize(w);
    count_population(ns, plants, res.population);
    res.step_seconds.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    progress.advance();
  }
  progress.finish();
  res.final_pass_removed = resolve_collisions(in, plants, ws);
  if (!res.population.empty()) {
    res.population.pop_back();
    count_population(ns, plants, res.population);
  }
  res.final = std::move(plants);
  log::info("final plants: ", res.final.size());
  return res;
}

std::vector<PlantRecord> describe_plants(const SimulationInput& in,
                                         const std::vector<PlantState>& plants) {
  const uint64_t root = root_key(in.seed);
  std::vector<Mask> masks;
  compute_masks(in, plants, masks);
  ViabilityContext ctx = viability_context(in.species.size(), plants, masks);
  std::vector<PlantRecord> out(plants.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, plants.size(), 512), [&](const auto& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const PlantState& p = plants[i];
      const SpeciesModel& sp = in.species[static_cast<size_t>(p.species)];
      double a = normalised_age(p.age, sp.ecology.max_age);
      PlantRecord& rec = out[i];
      rec.state = p;
      rec.y = in.ground.flat() ? 0.0 : in.ground.height(p.x, p.z);
      rec.mask = masks[i];
      rec.viability = viability(in.params, ctx, p.species, a, masks[i].canopy_radius);
      rec.instance = instance_choice(sp.growth, a);
      RandomStream rs(root, {kInstanceStream, p.id});
      rec.variant = static_cast<int>(rs.uniform_int(0, sp.growth.variants - 1));
      rec.yaw = rs.uniform(0.0, 2.0 * kPi);
    }
  });
  return out;
}

}  // namespace sylva::ecosystem
