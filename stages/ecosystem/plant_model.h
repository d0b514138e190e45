#pragma once
// The plant model of the ecosystem simulation: a plant's 3D mask as a function of species
// and age, the collision rules between two masks, the viability, and the mapping from a
// simulated plant to a model instance. Pure functions, no state; thread-safe.
//
// Beneš 2002, "A stochastic approach to the simulation of plant ecosystems"; the seed paper
// §"Ecosystem Simulation"; the reference's details and defects in forestgenerator.md §5.
//
// Frame: metres, y up, the forest floor is the (x, z) plane; heights are above the plant's
// base (the terrain under its stem), so masks are compared on height above ground.

#include <cstdint>
#include <span>
#include <vector>

#include "pipeline/formats/sizes_table.h"
#include "pipeline/recipe/ecosystem_params.h"
#include "pipeline/recipe/species_params.h"

namespace sylva::ecosystem {

// A plant's mask: two vertical cylinders standing on its base.
//   trunk  cylinder: radius trunk_radius, heights [0, height]  (ground to the plant's top,
//                    as the reference's trunk cylinder, which reaches the canopy top)
//   canopy cylinder: radius canopy_radius, heights [canopy_bottom, canopy_top]
struct Mask {
  double trunk_radius = 0;
  double canopy_radius = 0;
  double canopy_bottom = 0;
  double canopy_top = 0;
  double height = 0;

  // Radius of the stem zone, the reference's "half-radius circle": (r_t + r_c)/2.
  double stem_zone() const { return 0.5 * (trunk_radius + canopy_radius); }
};

// One species as the simulation sees it: the recipe's ecology and growth fields and its
// sizes table (K = i_max − i_min + 1 rows, row k at iterations i_min + k).
struct SpeciesModel {
  std::string name;
  SpeciesEcology ecology;
  SpeciesGrowth growth;
  SizesTable sizes;

  int stage_count() const { return growth.max_iterations - growth.min_iterations + 1; }
};

// Normalised age â = min(a / a_M, 1).
double normalised_age(int age, int max_age);

// The mask of a plant of normalised age â:
//   c = â·(K − 1), k = ⌊c⌋, t = c − k
//   row = lerp(sizes[k], sizes[min(k + 1, K − 1)], t)     (every column)
//   s   = lerp(s_min, s_max, â)
//   mask = s · row  (trunk_radius, canopy_radius, canopy_bottom, canopy_top, and
//                    height = max(height, canopy_top))
// so a seedling is stage 0 at s_min and a plant at a_M is the last stage at s_max, as the
// reference's min/max masks (§5.1), with the intermediate stages measured rather than
// extrapolated. Every value is finite: the sizes table is checked on reading.
Mask mask_at(const SpeciesModel& species, double normalised_age);

// ---- collision rules --------------------------------------------------------------
// Two plants p, q at horizontal distance d collide when any of these holds:
//   trunk–trunk:    d < zone_p + zone_q, zone = (r_t + r_c)/2 (stem zones; this implies the
//                   trunks themselves are apart, d ≥ r_t,p + r_t,q)
//   canopy–trunk:   d < r_c,p + r_t,q and p's canopy range (bottom_p, top_p) overlaps q's
//                   trunk range (0, height_q), i.e. q reaches into p's canopy (and q ↔ p)
//   canopy–canopy:  only with canopy_spacing σ > 0: d < σ·(r_c,p + r_c,q) and the canopy
//                   ranges overlap
// Ranges overlap when they share an open interval (lo_a < hi_b and lo_b < hi_a). Canopies
// overlapping at different heights, and (σ = 0) at the same height, are tolerated: a small
// tree lives under a large canopy when its top stays below that canopy's bottom, or its
// stem stays out of the canopy's radius, and the stem zones are apart.
// Inline: the initial placement and the collision phase call them in their innermost loops
// (tens of millions of times at 1 km²).
inline bool collides(const Mask& p, const Mask& q, double d2, double canopy_spacing);
// The initial placement's strict test: collides(), or the canopies overlap horizontally
// (d < r_c,p + r_c,q) at overlapping heights (the reference's canopy test).
inline bool collides_strict(const Mask& p, const Mask& q, double d2, double canopy_spacing);
// An upper bound of the distance at which collides_strict() can hold for masks no larger
// than these maxima.
double interaction_bound(double max_trunk_radius, double max_canopy_radius, bool strict,
                         double canopy_spacing);

namespace detail {
inline bool ranges_overlap(double lo_a, double hi_a, double lo_b, double hi_b) {
  return lo_a < hi_b && lo_b < hi_a;
}
}  // namespace detail

inline bool collides(const Mask& p, const Mask& q, double d2, double canopy_spacing) {
  double zones = p.stem_zone() + q.stem_zone();
  if (d2 < zones * zones) return true;
  double pq = p.canopy_radius + q.trunk_radius;
  if (d2 < pq * pq && detail::ranges_overlap(p.canopy_bottom, p.canopy_top, 0.0, q.height)) return true;
  double qp = q.canopy_radius + p.trunk_radius;
  if (d2 < qp * qp && detail::ranges_overlap(q.canopy_bottom, q.canopy_top, 0.0, p.height)) return true;
  if (canopy_spacing > 0) {
    double cc = canopy_spacing * (p.canopy_radius + q.canopy_radius);
    if (d2 < cc * cc &&
        detail::ranges_overlap(p.canopy_bottom, p.canopy_top, q.canopy_bottom, q.canopy_top))
      return true;
  }
  return false;
}

inline bool collides_strict(const Mask& p, const Mask& q, double d2, double canopy_spacing) {
  if (collides(p, q, d2, canopy_spacing)) return true;
  double cc = p.canopy_radius + q.canopy_radius;
  return d2 < cc * cc &&
         detail::ranges_overlap(p.canopy_bottom, p.canopy_top, q.canopy_bottom, q.canopy_top);
}

// ---- viability -------------------------------------------------------------------
// Global quantities of one step, computed once per step in O(n).
struct ViabilityContext {
  std::vector<double> species_area;  // A_s = Σ π r_c² over live plants of species s
  double total_area = 0;             // Σ_s A_s
  int species_alive = 0;             // species with at least one plant
  double r_min = 0, r_max = 0, r_avg = 0;  // canopy radius over all live plants
};

// v = w_r·v_r + (1 − w_r)·v_s, with (forestgenerator.md §5.5)
//   v_a = â/a_T for â < a_T, else (1 − â)/(1 − a_T)
//   v_s = f_s·v_a, f_s = 1 − A_s/A_total                 (negative feedback on abundance)
//   v_r = p + (m − p)·r̃/r̄ for r̃ < r̄, else m + (1 − m)(r̃ − r̄)/(1 − r̄)
//         with r̃ = (r_c − r_min)/(r_max − r_min), r̄ = (r_avg − r_min)/(r_max − r_min)
// and these fixes of the reference's degenerate cases:
//   - one species alive (A_s = A_total): no other species to compete with, f_s = 1 (the
//     reference's f_s = 0 made age irrelevant in single-species forests); also f_s = 1 when
//     A_total = 0;
//   - all radii (nearly) equal, r_max − r_min ≤ 1e-12·max(1, r_max), or r̄ within 1e-12 of
//     0 or 1: every plant is average, v_r = m (the reference divided 0 by 0).
// Always finite, in [0, 1].
double viability(const EcosystemParams& params, const ViabilityContext& ctx, int species,
                 double normalised_age, double canopy_radius);

// ---- plant → model instance ------------------------------------------------------
struct InstanceChoice {
  int growth_stage = 0;  // row of the sizes table, 0-based
  int iterations = 0;    // i_min + growth_stage
  double scale = 1;      // uniform scale factor of the stage's model
};
// t = â·(i_max + 1 − i_min); n = i_min + ⌊t⌋ clamped to [i_min, i_max];
// scale = lerp(s_min, s_max, t − ⌊t⌋), except s_max when the clamp applied (â = 1): the
// reference gave such plants i_max + 1 iterations (defect 7).
InstanceChoice instance_choice(const SpeciesGrowth& growth, double normalised_age);

}  // namespace sylva::ecosystem
