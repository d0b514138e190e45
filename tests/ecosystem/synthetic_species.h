#pragma once
// Synthetic species for the ecosystem tests and benchmark: plausible sizes tables (metres)
// without running the mesh stage.

#include <cmath>
#include <string>

#include "stages/ecosystem/plant_model.h"

namespace sylva::ecosystem::testing {

// Sizes per growth stage grow linearly from the `young` to the `old` values.
struct Shape {
  double trunk_radius[2];
  double canopy_radius[2];
  double canopy_bottom[2];
  double canopy_top[2];
};

inline SpeciesModel make_species(const std::string& name, int min_it, int max_it,
                                 const Shape& sh, double density = 0.5, int max_age = 200,
                                 double seed_radius_multiplier = 2.0) {
  SpeciesModel s;
  s.name = name;
  s.ecology.density = density;
  s.ecology.max_age = max_age;
  s.ecology.seed_radius_multiplier = seed_radius_multiplier;
  s.growth.min_iterations = min_it;
  s.growth.max_iterations = max_it;
  s.growth.min_scale_factor = 0.7;
  s.growth.max_scale_factor = 1.1;
  s.growth.variants = 3;
  s.sizes.species = name;
  const int k = max_it - min_it + 1;
  for (int i = 0; i < k; ++i) {
    double t = k == 1 ? 1.0 : static_cast<double>(i) / (k - 1);
    auto at = [&](const double (&v)[2]) { return v[0] + t * (v[1] - v[0]); };
    GrowthStageSize r;
    r.growth_stage = i;
    r.iterations = min_it + i;
    r.trunk_radius = at(sh.trunk_radius);
    r.canopy_radius = at(sh.canopy_radius);
    r.canopy_bottom = at(sh.canopy_bottom);
    r.canopy_top = at(sh.canopy_top);
    r.trunk_height = r.canopy_bottom;
    r.height = r.canopy_top;
    s.sizes.stages.push_back(r);
  }
  return s;
}

// A broad-crowned deciduous tree (oak-like), a narrow conifer, a small understory tree.
inline SpeciesModel broadleaf(double density = 0.5) {
  return make_species("broadleaf", 5, 9, {{0.08, 0.4}, {1.5, 5.0}, {1.2, 5.0}, {4.0, 20.0}},
                      density);
}
inline SpeciesModel conifer(double density = 0.5) {
  return make_species("conifer", 6, 12, {{0.05, 0.3}, {0.8, 2.8}, {0.4, 3.0}, {3.0, 25.0}},
                      density);
}
inline SpeciesModel understory(double density = 0.5) {
  return make_species("understory", 4, 7, {{0.03, 0.15}, {1.0, 2.5}, {0.3, 1.0}, {1.5, 7.0}},
                      density, 200, 2.75);
}

// The reference's default.yaml species set (6 species at density 0.5, forestgenerator.md
// §2.4) with plausible synthetic sizes in metres.
inline std::vector<SpeciesModel> default_scene_species() {
  return {
      make_species("tree1", 5, 9, {{0.1, 0.35}, {1.5, 4.5}, {1.5, 4.0}, {4.0, 16.0}}),
      make_species("oak", 8, 13, {{0.1, 0.45}, {1.8, 5.5}, {1.2, 3.5}, {4.0, 18.0}}),
      make_species("monopodial", 5, 9, {{0.06, 0.25}, {1.0, 3.0}, {0.8, 3.0}, {3.0, 14.0}}),
      make_species("aspen", 6, 11, {{0.06, 0.3}, {1.0, 3.2}, {2.0, 7.0}, {4.0, 20.0}}),
      make_species("poplar", 6, 18, {{0.06, 0.35}, {0.8, 2.5}, {0.5, 3.0}, {4.0, 24.0}}, 0.5,
                   200, 2.75),
      make_species("pine", 6, 16, {{0.05, 0.3}, {0.8, 2.8}, {0.4, 4.0}, {3.0, 25.0}}),
  };
}

}  // namespace sylva::ecosystem::testing
