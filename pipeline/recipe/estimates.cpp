#include "pipeline/recipe/estimates.h"

#include <cmath>

namespace sylva {

namespace {
// ⌊x⌋ as an integer, saturated (a density of 1e300 must not make the cast undefined).
int64_t floor_count(double x) {
  if (!(x < 9.2e18)) return INT64_MAX;
  return x <= 0 ? 0 : static_cast<int64_t>(std::floor(x));
}
int64_t add_saturated(int64_t a, int64_t b) { return a > INT64_MAX - b ? INT64_MAX : a + b; }
}  // namespace

double cover_instance_count(double base_density, double density, double width, int n_types) {
  if (n_types <= 0) return 0;
  return base_density * density * width * width / n_types;
}

std::vector<CoverEstimate> estimate_ground_cover(const TerrainParams& p, bool twigs) {
  const auto& gc = p.ground_cover;
  const double w = p.width;
  const std::string prefix = "terrain.ground_cover.";
  std::vector<CoverEstimate> out;
  auto add = [&](std::string name, std::string key, double requested) {
    out.push_back({std::move(name), prefix + key + ".density", requested, floor_count(requested)});
  };
  const std::pair<const char*, const BillboardParams*> boards[] = {
      {"grass", &gc.grass}, {"fern1", &gc.fern1}, {"fern2", &gc.fern2}};
  int n_boards = 0;
  for (const auto& [name, b] : boards) n_boards += b->density > 0 ? 1 : 0;
  for (const auto& [name, b] : boards)
    if (b->density > 0)
      add(name, name, cover_instance_count(kBillboardBaseDensity, b->density, w, n_boards));
  if (gc.fallen_leaves.density > 0)
    add("fallen_leaf", "fallen_leaves",
        cover_instance_count(kFallenLeafBaseDensity, gc.fallen_leaves.density, w, 1));
  if (twigs && gc.twigs.density > 0)
    add("twig", "twigs", cover_instance_count(kTwigBaseDensity, gc.twigs.density, w, 1));
  int n_models = 0;
  for (const auto& m : gc.models) n_models += m.density > 0 ? 1 : 0;
  for (size_t k = 0; k < gc.models.size(); ++k) {
    const auto& m = gc.models[k];
    if (m.density > 0)
      add("model:" + m.name, "models[" + std::to_string(k) + "]",
          cover_instance_count(kModelBaseDensity, m.density, w, n_models));
  }
  return out;
}

int64_t total_instances(const std::vector<CoverEstimate>& types) {
  int64_t n = 0;
  for (const auto& t : types) n = add_saturated(n, t.total);
  return n;
}

std::vector<int64_t> estimate_initial_plants(const EcosystemParams& e, double width,
                                             const std::vector<double>& densities) {
  std::vector<int64_t> out;
  const double ns = static_cast<double>(densities.size());
  for (double rho : densities)
    out.push_back(floor_count(width * width * e.base_density * rho / ns));
  return out;
}

double estimate_tile_vertices(const TerrainParams& p) {
  double total = 0;
  for (int d = 0; d <= p.depth; ++d) {
    const double n = p.tiles.vertices.empty() ? p.tiles.leaf_vertices
                                               : p.tiles.vertices.at(static_cast<size_t>(d));
    total += std::ldexp(1.0, 2 * d) * (n * n + 4 * n);
  }
  return total;
}

}  // namespace sylva
