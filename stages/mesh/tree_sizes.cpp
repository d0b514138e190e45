#include "stages/mesh/tree_sizes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

namespace sylva::mesh {

GrowthStageSize measure(const Skeleton& skel, const SpeciesGeometry& g, double scale) {
  const double a = g.ground_rotation * std::numbers::pi / 180;
  const double ca = std::cos(a), sa = std::sin(a);
  auto rot = [&](const glm::dvec3& v) {
    return glm::dvec3(v.x, ca * v.y - sa * v.z, sa * v.y + ca * v.z) * scale;
  };
  constexpr double inf = std::numeric_limits<double>::infinity();
  double top = 0, canopy_r = 0;
  double leaf_lo = inf, leaf_hi = -inf, branch_lo = inf, branch_hi = -inf;
  for (const auto& r : skel.rings) {
    glm::dvec3 c = rot(r.center);
    glm::dvec3 aa = rot(r.axis_a) / scale, bb = rot(r.axis_b) / scale;
    double rad = r.radius * scale;
    // Extremes of a circle: centre ± radius·sqrt(a_y² + b_y²) in y, likewise horizontally.
    double ext_y = rad * std::sqrt(aa.y * aa.y + bb.y * bb.y);
    top = std::max(top, c.y + ext_y);
    canopy_r = std::max(canopy_r, std::hypot(c.x, c.z) + rad);
    if (r.depth > 0) {
      branch_lo = std::min(branch_lo, c.y);
      branch_hi = std::max(branch_hi, c.y + ext_y);
    }
  }
  for (const auto& in : skel.instances) {
    const auto& s = g.sub_models[in.model];
    glm::dvec3 x = in.heading * (s.length * in.length_scale / scale);
    glm::dvec3 z = glm::cross(in.heading, in.up) * (s.width * in.width_scale / scale);
    for (double u : {0.0, 1.0})
      for (double w : {-0.5, 0.5}) {
        glm::dvec3 p = rot(in.position + x * u + z * w);
        top = std::max(top, p.y);
        canopy_r = std::max(canopy_r, std::hypot(p.x, p.z));
        leaf_lo = std::min(leaf_lo, p.y);
        leaf_hi = std::max(leaf_hi, p.y);
      }
  }
  GrowthStageSize out;
  out.height = top;
  out.trunk_radius = skel.rings.empty() ? 0 : skel.rings.front().radius * scale;
  out.trunk_height = std::clamp(std::min(branch_lo, leaf_lo), 0.0, top);
  if (leaf_lo <= leaf_hi) {
    out.canopy_bottom = std::max(0.0, leaf_lo), out.canopy_top = std::max(out.canopy_bottom, leaf_hi);
  } else if (branch_lo <= branch_hi) {
    out.canopy_bottom = std::max(0.0, branch_lo), out.canopy_top = std::max(out.canopy_bottom, branch_hi);
  } else {
    out.canopy_bottom = out.trunk_height, out.canopy_top = top;
  }
  out.canopy_radius = canopy_r;
  return out;
}

GrowthStageSize average(const std::vector<GrowthStageSize>& v) {
  GrowthStageSize m;
  if (v.empty()) return m;
  for (const auto& s : v) {
    m.trunk_radius += s.trunk_radius, m.trunk_height += s.trunk_height;
    m.canopy_radius += s.canopy_radius, m.canopy_bottom += s.canopy_bottom;
    m.canopy_top += s.canopy_top, m.height += s.height;
  }
  double n = static_cast<double>(v.size());
  m.trunk_radius /= n, m.trunk_height /= n, m.canopy_radius /= n;
  m.canopy_bottom /= n, m.canopy_top /= n, m.height /= n;
  m.canopy_top = std::max(m.canopy_top, m.canopy_bottom);
  return m;
}

}  // namespace sylva::mesh
