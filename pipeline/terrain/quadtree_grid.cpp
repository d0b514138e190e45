#include "pipeline/terrain/quadtree_grid.h"

#include <algorithm>
#include <cmath>

#include "pipeline/core/error.h"

namespace sylva::terrain {

std::string TileKey::name() const {
  return "L" + std::to_string(level) + "_" + std::to_string(i) + "_" + std::to_string(j);
}

QuadtreeGrid::QuadtreeGrid(double width, int depth) : width_(width), depth_(depth) {
  SYLVA_CHECK(width > 0);
  SYLVA_CHECK(depth >= 0 && depth <= 30);
}

double QuadtreeGrid::node_width(int level) const {
  return width_ / static_cast<double>(side(level));
}

int64_t QuadtreeGrid::level_count(int level) const { return side(level) * side(level); }

int64_t QuadtreeGrid::node_count() const { return (level_count(depth_ + 1) - 1) / 3; }

int64_t QuadtreeGrid::index(const TileKey& k) const {
  SYLVA_CHECK(k.level >= 0 && k.level <= depth_);
  SYLVA_CHECK(k.i >= 0 && k.i < side(k.level) && k.j >= 0 && k.j < side(k.level));
  return (level_count(k.level) - 1) / 3 + static_cast<int64_t>(k.j) * side(k.level) + k.i;
}

TileKey QuadtreeGrid::key(int64_t index) const {
  SYLVA_CHECK(index >= 0 && index < node_count());
  int level = 0;
  while ((level_count(level + 1) - 1) / 3 <= index) ++level;
  int64_t local = index - (level_count(level) - 1) / 3;
  return {level, static_cast<int>(local % side(level)), static_cast<int>(local / side(level))};
}

Bounds2 QuadtreeGrid::bounds(const TileKey& k) const {
  const double h = -0.5 * width_;
  const double s = node_width(k.level);
  return {h + k.i * s, h + k.j * s, h + (k.i + 1) * s, h + (k.j + 1) * s};
}

TileKey QuadtreeGrid::leaf_at(double x, double z) const {
  const double s = node_width(depth_);
  const int64_t n = side(depth_);
  auto cell = [&](double v) {
    double c = std::floor((v + 0.5 * width_) / s);
    return static_cast<int>(std::clamp<double>(c, 0.0, static_cast<double>(n - 1)));
  };
  return {depth_, cell(x), cell(z)};
}

}  // namespace sylva::terrain
