#include "stages/ecosystem/simulation.h"

#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <numbers>
#include <string>
#include <type_traits>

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
// An array of value-initialised elements on transparent huge pages where the system has
// them: the placement's grids are read at a random position per try, and with 4 KiB pages
// such a read (and its prefetch) also misses the TLB once a grid passes the TLB's reach
// (measured at 16 km², 2 MiB grids: ≈4 % of the placement; the grids grow with the area).
template <class T>
class HugePageArray {
 public:
  explicit HugePageArray(size_t n) : n_(n) {
    constexpr size_t kHuge = size_t{2} << 20;
    size_t bytes = std::max<size_t>(kHuge, (n * sizeof(T) + kHuge - 1) / kHuge * kHuge);
    data_ = static_cast<T*>(std::aligned_alloc(kHuge, bytes));
    if (!data_) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
    madvise(data_, bytes, MADV_HUGEPAGE);  // advice only: failure leaves 4 KiB pages
#endif
    std::uninitialized_value_construct_n(data_, n);
  }
  ~HugePageArray() { std::free(data_); }
  HugePageArray(const HugePageArray&) = delete;
  HugePageArray& operator=(const HugePageArray&) = delete;
  T& operator[](size_t i) { return data_[i]; }
  const T& operator[](size_t i) const { return data_[i]; }
  size_t size() const { return n_; }

 private:
  static_assert(std::is_trivially_destructible_v<T>);
  size_t n_;
  T* data_ = nullptr;
};

// Squared collision distances between placement mask ids: limits(p, strict)[q] is the
// largest squared distance of the rules of collides_strict (strict) or collides that apply
// to masks p and q, so that collides…(p, q, d²) == (d² < limits(p, strict)[q]) exactly: each
// rule is "d² < r²" with r² computed as there, a disjunction of them is d² below their
// maximum, and the stem-zone rule always applies. One comparison per placed plant instead
// of a mask, and a bucket entry holds a 4-byte id instead of a 40-byte mask. Tabulated up
// to kMaxTabulated masks (16 MiB for the default 5 species × 200 ages); beyond, each
// value is computed when needed (the same value, only slower).
class PlacementTable {
 public:
  static constexpr size_t kMaxTabulated = 2048;  // 64 MiB of table

  // The distances for one candidate mask p and one pass.
  class Limits {
   public:
    double operator[](uint32_t q) const {
      return row_ ? row_[q] : limit((*masks_)[p_], (*masks_)[q], sigma_, strict_);
    }

   private:
    friend class PlacementTable;
    const double* row_ = nullptr;
    const std::vector<Mask>* masks_ = nullptr;
    uint32_t p_ = 0;
    double sigma_ = 0;
    bool strict_ = false;
  };

  PlacementTable(const std::vector<Mask>& masks, double sigma)
      : masks_(masks), m_(masks.size()), sigma_(sigma) {
    if (m_ > kMaxTabulated) return;
    table_.resize(2 * m_ * m_);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, m_, 16), [&](const auto& r) {
      for (size_t p = r.begin(); p != r.end(); ++p)
        for (size_t q = 0; q < m_; ++q) {
          table_[(2 * p) * m_ + q] = limit(masks[p], masks[q], sigma, true);
          table_[(2 * p + 1) * m_ + q] = limit(masks[p], masks[q], sigma, false);
        }
    });
  }
  Limits limits(uint32_t p, bool strict) const {
    Limits l;
    if (!table_.empty()) l.row_ = table_.data() + (2 * static_cast<size_t>(p) + (strict ? 0 : 1)) * m_;
    l.masks_ = &masks_, l.p_ = p, l.sigma_ = sigma_, l.strict_ = strict;
    return l;
  }

  // Mirrors collides() and collides_strict() (plant_model.h) rule by rule.
  static double limit(const Mask& p, const Mask& q, double sigma, bool strict) {
    double zones = p.stem_zone() + q.stem_zone();
    double r2 = zones * zones;
    double pq = p.canopy_radius + q.trunk_radius;
    if (detail::ranges_overlap(p.canopy_bottom, p.canopy_top, 0.0, q.height)) r2 = std::max(r2, pq * pq);
    double qp = q.canopy_radius + p.trunk_radius;
    if (detail::ranges_overlap(q.canopy_bottom, q.canopy_top, 0.0, p.height)) r2 = std::max(r2, qp * qp);
    bool canopies = detail::ranges_overlap(p.canopy_bottom, p.canopy_top, q.canopy_bottom, q.canopy_top);
    if (sigma > 0 && canopies) {
      double cc = sigma * (p.canopy_radius + q.canopy_radius);
      r2 = std::max(r2, cc * cc);
    }
    if (strict && canopies) {
      double cc = p.canopy_radius + q.canopy_radius;
      r2 = std::max(r2, cc * cc);
    }
    return r2;
  }

 private:
  const std::vector<Mask>& masks_;
  size_t m_;
  double sigma_;
  std::vector<double> table_;
};

// A raster of rejection hints: each pixel names one placed plant, the one whose canopy
// reaches deepest over the pixel's centre (largest r_c − distance). A try first tests that
// plant alone: in a saturated forest it rejects 84 % of the tries (4 km², default species),
// in one read of one pixel instead of the 3×3 buckets. A pixel is 8 bytes, so the raster
// stays near cache size (≈2 MiB at 16 km², ≈15 MiB at 100 km², default species): the
// plant's mask id and its position to within
// `step_` of the pixel's centre, so the test is conservative: it rejects only when the
// rounded distance is short of the limit by more than the rounding can make up (`slack_`),
// which implies the exact test collides…(d²) of fits(); a try it does not reject goes to
// fits(). fits() is a conjunction over the placed plants, so hints change the cost, never
// the result.
class RejectionHints {
 public:
  // `reach` bounds every canopy radius and every collision distance of the placement
  // (interaction_bound(…, strict) does: canopy_spacing ≤ 1), i.e. every limit ≤ reach².
  RejectionHints(double width, int side, double reach, const std::vector<Mask>& masks)
      : half_(0.5 * width), n_(side), pixel_(width / side), masks_(masks),
        pixels_(static_cast<size_t>(side) * static_cast<size_t>(side)) {
    // Offsets up to reach + a pixel in 16 bits, rounded to the nearest step.
    step_ = (reach + pixel_) / 32000.0;
    // |true − rounded distance| ≤ m, with m covering the offset rounding (√2·step/2) and the
    // floating-point error of the centres (ulps of half_); true d² ≤ d̃² + 2·m·d̃ + m², and
    // d̃ < reach where a rejection is possible; plus 1e-12·reach² for the rounding of the
    // exact test's own d² (a few ulps).
    const double m = step_ + 1e-9 * std::max(1.0, half_);
    const double r = reach * (1 + 1e-9);
    slack_ = 2.0 * m * r + m * m + 1e-12 * r * r;
  }
  struct Pixel {
    size_t index;
    int px, pz;
  };
  Pixel pixel(double x, double z) const {
    int px = coord(x), pz = coord(z);
    return {static_cast<size_t>(pz) * static_cast<size_t>(n_) + static_cast<size_t>(px), px, pz};
  }
  void prefetch(const Pixel& p) const { __builtin_prefetch(&hints_at(p.index)); }
  // Whether pixel p's plant provably rejects (x, z).
  bool rejects(const Pixel& p, const PlacementTable::Limits& limits, double x, double z) const {
    const Hint& h = hints_at(p.index);
    if (h.mask == kNone) return false;
    double dx = x - (centre(p.px) + h.dx * step_), dz = z - (centre(p.pz) + h.dz * step_);
    return dx * dx + dz * dz + slack_ < limits[h.mask];
  }
  void insert(double x, double z, uint32_t mask) {
    const double r = masks_[mask].canopy_radius;
    const int x0 = coord(x - r), x1 = coord(x + r), z0 = coord(z - r), z1 = coord(z + r);
    for (int pz = z0; pz <= z1; ++pz)
      for (int px = x0; px <= x1; ++px) {
        Hint& h = pixels_[static_cast<size_t>(pz) * n_ + px];
        const double cx = centre(px), cz = centre(pz);
        double depth = r - std::hypot(cx - x, cz - z);
        if (depth <= 0) continue;
        if (h.mask != kNone &&
            depth <= masks_[h.mask].canopy_radius - std::hypot(h.dx * step_, h.dz * step_))
          continue;
        h.dx = static_cast<int16_t>(std::lround((x - cx) / step_));
        h.dz = static_cast<int16_t>(std::lround((z - cz) / step_));
        h.mask = mask;
      }
  }

 private:
  static constexpr uint32_t kNone = ~0u;
  struct Hint {
    int16_t dx = 0, dz = 0;  // the plant's offset from the pixel's centre, in steps
    uint32_t mask = kNone;
  };
  const Hint& hints_at(size_t i) const { return pixels_[i]; }
  double centre(int p) const { return -half_ + (p + 0.5) * pixel_; }
  // By the reciprocal (a division per try was measurable): any pixel works, insert() and
  // rejects() only need the same one for the same position, and the centre of the one used.
  // Truncation clamped at 0 is floor clamped at 0, without floor's slow SSE2 sequence.
  int coord(double v) const {
    return std::clamp(static_cast<int>((v + half_) * inv_pixel_), 0, n_ - 1);
  }
  double half_;
  int n_;
  double pixel_, inv_pixel_ = 1 / pixel_;
  double step_ = 1, slack_ = 0;
  const std::vector<Mask>& masks_;
  HugePageArray<Hint> pixels_;
};

// The placed plants by bucket, in one flat row-major array of cache-line buckets: a try
// reads its own bucket in one line (one miss, prefetchable) rather than through a vector
// header to a heap block. A bucket holds kInline plants inline and the rest in an
// overflow list (rare: a bucket is as wide as the largest interaction distance).
class PlacementGrid {
 public:
  explicit PlacementGrid(int n) : buckets_(static_cast<size_t>(n) * static_cast<size_t>(n)) {}
  void prefetch(size_t b) const { __builtin_prefetch(&buckets_[b]); }
  void insert(size_t b, double x, double z, uint32_t mask) {
    Bucket& k = buckets_[b];
    if (k.count < kInline) {
      k.x[k.count] = x, k.z[k.count] = z, k.mask[k.count] = mask;
    } else {
      if (k.count == kInline) {
        k.overflow = static_cast<uint32_t>(overflow_.size());
        overflow_.emplace_back();
      }
      overflow_[k.overflow].push_back({x, z, mask});
    }
    ++k.count;
  }
  // Whether (x, z) is clear of every plant of bucket b: d² ≥ limits[mask] for each.
  bool clear_of(size_t b, const PlacementTable::Limits& limits, double x, double z) const {
    const Bucket& k = buckets_[b];
    const uint32_t inl = std::min<uint32_t>(k.count, kInline);
    for (uint32_t j = 0; j < inl; ++j) {
      double dx = x - k.x[j], dz = z - k.z[j];
      if (dx * dx + dz * dz < limits[k.mask[j]]) return false;
    }
    if (k.count > kInline)
      for (const Entry& e : overflow_[k.overflow]) {
        double dx = x - e.x, dz = z - e.z;
        if (dx * dx + dz * dz < limits[e.mask]) return false;
      }
    return true;
  }

 private:
  static constexpr uint32_t kInline = 2;
  struct Entry {
    double x, z;
    uint32_t mask;
  };
  struct alignas(64) Bucket {
    uint32_t count = 0, overflow = 0;
    uint32_t mask[kInline] = {};
    double x[kInline] = {}, z[kInline] = {};
  };
  HugePageArray<Bucket> buckets_;
  std::vector<std::vector<Entry>> overflow_;
};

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

  // Masks by id: a candidate's mask depends only on (species, age), so the placement works
  // with a mask id per plant and a table of squared collision distances between mask ids
  // (PlacementTable) instead of carrying and comparing whole masks.
  std::vector<uint32_t> mask_base(ns + 1, 0);
  for (size_t s = 0; s < ns; ++s)
    mask_base[s + 1] = mask_base[s] + static_cast<uint32_t>(in.species[s].ecology.max_age);
  std::vector<Mask> mask_of(mask_base[ns]);
  for (size_t s = 0; s < ns; ++s) {
    const SpeciesModel& sp = in.species[s];
    for (int a = 0; a < sp.ecology.max_age; ++a)
      mask_of[mask_base[s] + static_cast<uint32_t>(a)] =
          mask_at(sp, normalised_age(a, sp.ecology.max_age));
  }
  struct Candidate {
    PlantState state;
    uint32_t mask_id;
    double canopy_radius;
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
      c.mask_id = mask_base[s] + static_cast<uint32_t>(c.state.age);
      const Mask& m = mask_of[c.mask_id];
      c.canopy_radius = m.canopy_radius;
      max_rt = std::max(max_rt, m.trunk_radius);
      max_rc = std::max(max_rc, m.canopy_radius);
    }
    std::stable_sort(per_species[s].begin(), per_species[s].end(),
                     [](const Candidate& a, const Candidate& b) {
                       return a.canopy_radius > b.canopy_radius;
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
  // Truncation clamped at 0 is floor clamped at 0 (the same bucket), and cheaper.
  auto coord = [&](double v) { return std::clamp(static_cast<int>((v + half) / cell), 0, n - 1); };
  const PlacementTable table(mask_of, in.params.canopy_spacing);
  PlacementGrid grid(n);
  // Pixels a third of a bucket (measured at 16 km²: 2× or 6× finer is slower, 4× the same).
  RejectionHints hints(w, std::min(3 * n, 8192), bound, mask_of);
  std::vector<PlantState> placed;
  placed.reserve(order.size());
  // fits() is a conjunction over the 3×3 buckets, so its order is free: the own bucket
  // first, whose plants are the nearest and most likely to reject the try.
  auto fits = [&](const PlacementTable::Limits& limits, double x, double z, int cx, int cz) {
    if (!grid.clear_of(static_cast<size_t>(cz) * n + cx, limits, x, z)) return false;
    for (int bz = std::max(0, cz - 1); bz <= std::min(n - 1, cz + 1); ++bz)
      for (int bx = std::max(0, cx - 1); bx <= std::min(n - 1, cx + 1); ++bx)
        if ((bx != cx || bz != cz) && !grid.clear_of(static_cast<size_t>(bz) * n + bx, limits, x, z))
          return false;
    return true;
  };
  // The search of one candidate: tries t = 0 … T−1 of pass 0 (strict), then of pass 1
  // (relaxed), drawing (x, z) from the plant's own stream; stops at the first try that
  // fits the plants in the buckets and the terrain preferences. Try t of pass p is the
  // stream's draws 2g and 2g + 1, g = p·T + t (counter-based: any try can be drawn
  // directly), so the search works ahead of the try under test: the tries are independent
  // and each reads memory at a random position, so prefetching overlaps those reads while
  // the tries are still decided in order (the first that fits wins, as before).
  const int tries = in.params.placement_tries;
  struct Search {
    uint64_t key = 0;
    int pass = 0, t = 0;
    bool found = false;
    double x = 0, z = 0;
  };
  auto search = [&](const Candidate& c, Search& s) {
    const SpeciesModel& sp = in.species[static_cast<size_t>(c.state.species)];
    s.found = false;
    // Two stages ahead of the try under test: kAhead tries ahead, draw and prefetch the
    // hint pixel; kHinted tries ahead, test the hint (its line has arrived by then) and,
    // only for the tries it does not reject, prefetch the own bucket that fits() reads.
    constexpr int kAhead = 8, kHinted = 4;
    struct Try {
      double x, z;
      RejectionHints::Pixel hint;
      bool rejected;  // by the hint
      int cx, cz;     // the bucket, when not rejected
    } ahead[kAhead];
    auto draw = [&](int t, Try& a) {
      RandomStream rs(s.key, 2 * (static_cast<uint64_t>(s.pass) * static_cast<uint64_t>(tries) +
                                  static_cast<uint64_t>(t)));
      a.x = rs.uniform(-half, half), a.z = rs.uniform(-half, half);
      a.hint = hints.pixel(a.x, a.z);
      hints.prefetch(a.hint);
    };
    auto hint = [&](const PlacementTable::Limits& limits, Try& a) {
      a.rejected = hints.rejects(a.hint, limits, a.x, a.z);
      if (a.rejected) return;
      a.cx = coord(a.x), a.cz = coord(a.z);
      grid.prefetch(static_cast<size_t>(a.cz) * n + a.cx);
    };
    for (; s.pass < 2; ++s.pass, s.t = 0) {
      const PlacementTable::Limits limits = table.limits(c.mask_id, s.pass == 0);
      for (int k = 0; k < kAhead && s.t + k < tries; ++k) {
        draw(s.t + k, ahead[(s.t + k) % kAhead]);
        if (k < kHinted) hint(limits, ahead[(s.t + k) % kAhead]);
      }
      for (; s.t < tries; ++s.t) {
        const Try a = ahead[s.t % kAhead];
        if (s.t + kAhead < tries) draw(s.t + kAhead, ahead[s.t % kAhead]);
        if (s.t + kHinted < tries) hint(limits, ahead[(s.t + kHinted) % kAhead]);
        // Both tests are pure; the cheaper, more often failing one first.
        if (a.rejected || !fits(limits, a.x, a.z, a.cx, a.cz) || !acceptable(in, sp, a.x, a.z))
          continue;
        s.x = a.x, s.z = a.z, s.found = true;
        return;
      }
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
        s.key = RandomStream(root, {kPlaceStream, order[k]->state.id}).key();
        search(*order[k], s);
      }
    });
    for (size_t k = b0; k < b1; ++k) {
      const Candidate& c = *order[k];
      Search& s = searches[k - b0];
      PlacementReport& rep = report[static_cast<size_t>(c.state.species)];
      if (s.found && k > b0 &&
          !fits(table.limits(c.mask_id, s.pass == 0), s.x, s.z, coord(s.x), coord(s.z))) {
        ++s.t;
        search(c, s);
      }
      if (!s.found) {
        rep.dropped++;
        continue;
      }
      PlantState p = c.state;
      p.x = s.x, p.z = s.z;
      grid.insert(static_cast<size_t>(coord(s.z)) * n + coord(s.x), s.x, s.z, c.mask_id);
      hints.insert(s.x, s.z, c.mask_id);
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
