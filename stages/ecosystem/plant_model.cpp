#include "stages/ecosystem/plant_model.h"

#include <algorithm>
#include <cmath>

namespace sylva::ecosystem {

namespace {
double lerp(double a, double b, double t) { return a + (b - a) * t; }
}  // namespace

double normalised_age(int age, int max_age) {
  if (max_age <= 0) return 1.0;
  return std::min(static_cast<double>(age) / static_cast<double>(max_age), 1.0);
}

Mask mask_at(const SpeciesModel& species, double a) {
  const auto& rows = species.sizes.stages;
  const int k_count = static_cast<int>(rows.size());
  a = std::clamp(a, 0.0, 1.0);
  double c = a * static_cast<double>(k_count - 1);
  int k = std::min(static_cast<int>(std::floor(c)), k_count - 1);
  int k1 = std::min(k + 1, k_count - 1);
  double t = c - static_cast<double>(k);
  const GrowthStageSize& r0 = rows[static_cast<size_t>(k)];
  const GrowthStageSize& r1 = rows[static_cast<size_t>(k1)];
  double s = lerp(species.growth.min_scale_factor, species.growth.max_scale_factor, a);
  Mask m;
  m.trunk_radius = s * lerp(r0.trunk_radius, r1.trunk_radius, t);
  m.canopy_radius = s * lerp(r0.canopy_radius, r1.canopy_radius, t);
  m.canopy_bottom = s * lerp(r0.canopy_bottom, r1.canopy_bottom, t);
  m.canopy_top = s * lerp(r0.canopy_top, r1.canopy_top, t);
  m.height = std::max(s * lerp(r0.height, r1.height, t), m.canopy_top);
  return m;
}

double interaction_bound(double max_trunk_radius, double max_canopy_radius, bool strict,
                         double canopy_spacing) {
  // zones ≤ r_t + r_c; canopy–trunk ≤ r_c + r_t; canopy–canopy ≤ σ·2·r_c (strict: σ = 1).
  double b = max_trunk_radius + max_canopy_radius;
  double sigma = strict ? 1.0 : canopy_spacing;
  return std::max(b, 2.0 * sigma * max_canopy_radius);
}

double viability(const EcosystemParams& params, const ViabilityContext& ctx, int species,
                 double a, double canopy_radius) {
  const double a_t = params.age_threshold;
  double v_a = a < a_t ? a / a_t : (1.0 - a) / (1.0 - a_t);
  v_a = std::clamp(v_a, 0.0, 1.0);

  double f_s = 1.0;
  if (ctx.species_alive > 1 && ctx.total_area > 0)
    f_s = std::clamp(1.0 - ctx.species_area[static_cast<size_t>(species)] / ctx.total_area,
                     0.0, 1.0);
  double v_s = f_s * v_a;

  const double p = params.small_radius_viability;
  const double m = params.average_radius_viability;
  double v_r = m;
  double range = ctx.r_max - ctx.r_min;
  const double eps = 1e-12;
  if (range > eps * std::max(1.0, ctx.r_max)) {
    double rt = std::clamp((canopy_radius - ctx.r_min) / range, 0.0, 1.0);
    double rb = (ctx.r_avg - ctx.r_min) / range;
    if (rb > eps && rb < 1.0 - eps)
      v_r = rt < rb ? p + (m - p) * rt / rb : m + (1.0 - m) * (rt - rb) / (1.0 - rb);
  }
  double w = params.radius_weight;
  return w * v_r + (1.0 - w) * v_s;
}

InstanceChoice instance_choice(const SpeciesGrowth& growth, double a) {
  const int span = growth.max_iterations + 1 - growth.min_iterations;
  a = std::clamp(a, 0.0, 1.0);
  double t = a * static_cast<double>(span);
  double whole = std::floor(t);
  InstanceChoice c;
  int stage = static_cast<int>(whole);
  double frac = t - whole;
  if (stage > span - 1) {
    stage = span - 1;
    frac = 1.0;
  }
  c.growth_stage = stage;
  c.iterations = growth.min_iterations + stage;
  c.scale = lerp(growth.min_scale_factor, growth.max_scale_factor, frac);
  return c;
}

}  // namespace sylva::ecosystem
