// The writers' geometry: tree masks as COCO RLE, the envelope visibility estimate, forward
// flow from depth and two poses, rotation → quaternion.
#include <algorithm>
#include <array>
#include <cmath>
#include <glm/mat3x3.hpp>
#include <limits>
#include <unordered_map>

#include "pipeline/core/error.h"
#include "stages/dataset/writers.h"

namespace sylva::dataset_writers {

// ---- tree masks ------------------------------------------------------------------------

std::vector<TreeMask> tree_masks(const std::vector<uint32_t>& instance, int width, int height) {
  SYLVA_CHECK_EQ(instance.size(), static_cast<size_t>(width) * height);
  struct Open {
    TreeMask mask;
    uint64_t end = 0;  // column-major index one past the tree's last pixel so far
  };
  std::vector<Open> open;
  std::unordered_map<uint32_t, size_t> index;
  uint32_t last_id = std::numeric_limits<uint32_t>::max();
  size_t last = 0;
  const uint64_t h = static_cast<uint64_t>(height);
  for (int x = 0; x < width; ++x) {
    for (int y = 0; y < height; ++y) {
      const uint32_t id = instance[static_cast<size_t>(y) * width + x];
      if (id >= kTreeIdLimit) continue;
      if (id != last_id) {
        auto [it, added] = index.try_emplace(id, open.size());
        if (added) {
          open.emplace_back();
          open.back().mask.plant_id = id;
        }
        last_id = id, last = it->second;
      }
      Open& o = open[last];
      TreeMask& m = o.mask;
      const uint64_t k = static_cast<uint64_t>(x) * h + static_cast<uint64_t>(y);
      if (!m.counts.empty() && o.end == k) {
        ++m.counts.back();
      } else {
        m.counts.push_back(static_cast<uint32_t>(k - o.end));  // background run (may be 0)
        m.counts.push_back(1);
      }
      o.end = k + 1;
      ++m.area;
      if (m.x1 < 0) m.x0 = x, m.x1 = x, m.y0 = y, m.y1 = y;
      m.x0 = std::min(m.x0, x), m.x1 = std::max(m.x1, x);
      m.y0 = std::min(m.y0, y), m.y1 = std::max(m.y1, y);
    }
  }
  const uint64_t total = static_cast<uint64_t>(width) * h;
  std::vector<TreeMask> out;
  out.reserve(open.size());
  for (Open& o : open) {
    if (o.end < total) o.mask.counts.push_back(static_cast<uint32_t>(total - o.end));
    out.push_back(std::move(o.mask));
  }
  std::sort(out.begin(), out.end(),
            [](const TreeMask& a, const TreeMask& b) { return a.plant_id < b.plant_id; });
  return out;
}

// ---- envelope visibility ---------------------------------------------------------------

namespace {

// Entry depth (ray parameter; the direction has unit planar depth) of the ray o + t·d,
// t >= 0, into the vertical cylinder of radius r about (bx, bz) over y in [ya, yb]; < 0
// when it misses.
inline double cylinder_entry(const glm::dvec3& o, const glm::dvec3& d, double bx, double bz,
                             double r, double ya, double yb) {
  if (!(r > 0) || !(yb > ya)) return -1;
  double lo = 0, hi = std::numeric_limits<double>::infinity();
  const double ox = o.x - bx, oz = o.z - bz;
  const double a = d.x * d.x + d.z * d.z;
  const double c = ox * ox + oz * oz - r * r;
  if (a < 1e-18) {
    if (c > 0) return -1;
  } else {
    const double b = 2 * (ox * d.x + oz * d.z);
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return -1;
    const double s = std::sqrt(disc);
    lo = std::max(lo, (-b - s) / (2 * a));
    hi = std::min(hi, (-b + s) / (2 * a));
  }
  if (std::abs(d.y) < 1e-18) {
    if (o.y < ya || o.y > yb) return -1;
  } else {
    double s0 = (ya - o.y) / d.y, s1 = (yb - o.y) / d.y;
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0);
    hi = std::min(hi, s1);
  }
  return lo <= hi ? lo : -1;
}

}  // namespace

Visibility visible_fraction(const Envelope& env, uint32_t plant_id, const ShotCamera& cam,
                            const FrameData& frame) {
  Visibility vis;
  const int W = frame.width, H = frame.height;
  const double R = std::max(env.trunk_radius, env.crown_radius);
  const double top = std::max(env.crown_top, env.crown_bottom);
  // ---- the pixel rectangle holding the projection (conservative: the bounding box's corners)
  const int ext_x0 = -kOutsideFrames * W, ext_x1 = (1 + kOutsideFrames) * W - 1;
  const int ext_y0 = -kOutsideFrames * H, ext_y1 = (1 + kOutsideFrames) * H - 1;
  int rx0 = ext_x0, rx1 = ext_x1, ry0 = ext_y0, ry1 = ext_y1;
  {
    bool behind = false;
    double ux0 = 1e300, ux1 = -1e300, vy0 = 1e300, vy1 = -1e300;
    for (int k = 0; k < 8; ++k) {
      const glm::dvec3 p(env.base.x + ((k & 1) ? R : -R), env.base.y + ((k & 2) ? top : 0.0),
                         env.base.z + ((k & 4) ? R : -R));
      const glm::dvec3 c = cam.to_camera(p);
      if (c.z <= 1e-6) {
        behind = true;
        break;
      }
      const double u = cam.fx * c.x / c.z + cam.cx, v = cam.fy * c.y / c.z + cam.cy;
      ux0 = std::min(ux0, u), ux1 = std::max(ux1, u), vy0 = std::min(vy0, v),
      vy1 = std::max(vy1, v);
    }
    if (!behind) {
      auto clampi = [](double v, int lo, int hi) {
        return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
      };
      rx0 = clampi(std::floor(ux0 - 1), ext_x0, ext_x1),
      rx1 = clampi(std::ceil(ux1 + 1), ext_x0, ext_x1);
      ry0 = clampi(std::floor(vy0 - 1), ext_y0, ext_y1),
      ry1 = clampi(std::ceil(vy1 + 1), ext_y0, ext_y1);
    }
  }
  // ---- rays through pixel centres: d = R_wc · ((u - cx)/fx, (v - cy)/fy, 1), whose
  //      parameter is the planar depth
  const glm::dmat3 rwc(cam.world_from_cv);
  const glm::dvec3 o = cam.centre();
  const glm::dvec3 du = rwc[0] / cam.fx;
  const double ya = env.base.y, yb = env.base.y + env.crown_bottom, yc = env.base.y + top;
  auto entry = [&](const glm::dvec3& d) {
    double t = cylinder_entry(o, d, env.base.x, env.base.z, env.trunk_radius, ya, yb);
    const double t2 = cylinder_entry(o, d, env.base.x, env.base.z, env.crown_radius, yb, yc);
    if (t2 >= 0 && (t < 0 || t2 < t)) t = t2;
    return t;
  };
  const int S = kOutsideStride;
  auto first_grid = [S](int v) {
    return v + ((S - v % S) % S + S) % S;
  };  // smallest x >= v, x ≡ 0 (mod S)
  for (int y = ry0; y <= ry1; ++y) {
    const bool row_in = y >= 0 && y < H;
    const bool row_grid = ((y % S) + S) % S == 0;
    if (!row_in && !row_grid) continue;
    const glm::dvec3 d0 = rwc[1] * ((y + 0.5 - cam.cy) / cam.fy) + rwc[2] + du * (0.5 - cam.cx);
    // Columns whose rays meet the infinite cylinders at all: with d(x) = d0 + du·x the
    // discriminant of the ray-cylinder quadratic is itself quadratic in x, so the columns
    // form an interval per cylinder (the whole row when the camera is inside one).
    int xa = rx1 + 1, xb = rx0 - 1;
    const std::array<std::array<double, 3>, 2> cylinders = {
        {{env.trunk_radius, ya, yb}, {env.crown_radius, yb, yc}}};
    for (const auto& [r, y_lo, y_hi] : cylinders) {
      if (!(r > 0) || !(y_hi > y_lo)) continue;
      const double ox = o.x - env.base.x, oz = o.z - env.base.z;
      const double c = ox * ox + oz * oz - r * r;
      // a(x) = a0 + a1 x + a2 x², b(x) = b0 + b1 x, disc = b² - 4ac
      const double a0 = d0.x * d0.x + d0.z * d0.z, a1 = 2 * (d0.x * du.x + d0.z * du.z),
                   a2 = du.x * du.x + du.z * du.z;
      const double b0 = 2 * (ox * d0.x + oz * d0.z), b1 = 2 * (ox * du.x + oz * du.z);
      const double q2 = b1 * b1 - 4 * c * a2, q1 = 2 * b0 * b1 - 4 * c * a1,
                   q0 = b0 * b0 - 4 * c * a0;
      int lo = rx0, hi = rx1;
      if (c > 0 && q2 < 0) {
        const double disc = q1 * q1 - 4 * q2 * q0;
        if (disc < 0) continue;  // no column of this row meets the cylinder
        const double s = std::sqrt(disc);
        double x0 = (-q1 + s) / (2 * q2), x1 = (-q1 - s) / (2 * q2);
        if (x0 > x1) std::swap(x0, x1);
        lo = static_cast<int>(std::max<double>(rx0, std::floor(x0) - 1));
        hi = static_cast<int>(std::min<double>(rx1, std::ceil(x1) + 1));
      }
      // the cylinder's height range: a camera below it sees it only looking up, above it
      // only looking down (d.y is linear along the row: its extremes are at the ends)
      const double dy_a = d0.y + du.y * lo, dy_b = d0.y + du.y * hi;
      if (o.y < y_lo && std::max(dy_a, dy_b) <= 0) continue;
      if (o.y > y_hi && std::min(dy_a, dy_b) >= 0) continue;
      xa = std::min(xa, lo), xb = std::max(xb, hi);
    }
    if (xa > xb) continue;
    auto outside = [&](int x) {  // a grid sample beyond the frame: S² pixels of projection
      if (entry(d0 + du * static_cast<double>(x)) >= 0) vis.envelope_pixels += S * S;
    };
    auto inside = [&](int x) {
      const double t = entry(d0 + du * static_cast<double>(x));
      if (t < 0) return;
      vis.envelope_pixels += 1;
      const size_t p = frame.at(x, y);
      if (frame.instance[p] == plant_id ||
          !(frame.z[p] < t - (kVisibleToleranceMetres + kVisibleToleranceRelative * t)))
        vis.visible_pixels += 1;
    };
    if (row_in) {
      if (row_grid)
        for (int x = first_grid(xa); x <= std::min(xb, -1); x += S) outside(x);
      for (int x = std::max(xa, 0); x <= std::min(xb, W - 1); ++x) inside(x);
      if (row_grid)
        for (int x = first_grid(std::max(xa, W)); x <= xb; x += S) outside(x);
    } else {
      for (int x = first_grid(xa); x <= xb; x += S) outside(x);
    }
  }
  return vis;
}

// ---- flow -----------------------------------------------------------------------------

FlowImage compute_flow(const FrameData& a, const ShotCamera& ca, const FrameData& b,
                       const ShotCamera& cb, double tol_rel, double tol_min) {
  FlowImage f;
  f.width = a.width, f.height = a.height;
  const size_t n = static_cast<size_t>(a.width) * a.height;
  f.u.assign(n, 0.f), f.v.assign(n, 0.f), f.valid.assign(n, 0);
  // b's camera coordinates of a's camera-space point: M = cv_from_world(b) · world_from_cv(a)
  const glm::dmat4 m = cb.cv_from_world * ca.world_from_cv;
  const bool same = ca.world_from_cv == cb.world_from_cv && ca.fx == cb.fx && ca.fy == cb.fy &&
                    ca.cx == cb.cx && ca.cy == cb.cy;
  for (int y = 0; y < a.height; ++y) {
    const double yn = (y + 0.5 - ca.cy) / ca.fy;
    for (int x = 0; x < a.width; ++x) {
      const size_t p = a.at(x, y);
      const double z = a.z[p];
      if (!std::isfinite(z) || !(z > 0)) continue;  // sky: no point
      double du = 0, dv = 0, ub = x + 0.5, vb = y + 0.5, zb = z;
      if (!same) {
        const double xn = (x + 0.5 - ca.cx) / ca.fx;
        const glm::dvec4 c = m * glm::dvec4(xn * z, yn * z, z, 1.0);
        zb = c.z;
        if (!(zb > 1e-9)) continue;  // behind the next camera
        ub = cb.fx * c.x / zb + cb.cx, vb = cb.fy * c.y / zb + cb.cy;
        du = ub - (x + 0.5), dv = vb - (y + 0.5);
      }
      f.u[p] = static_cast<float>(du), f.v[p] = static_cast<float>(dv);
      if (!(ub >= 0 && ub < b.width && vb >= 0 && vb < b.height)) continue;  // leaves the frame
      const size_t q = b.at(static_cast<int>(ub), static_cast<int>(vb));
      const double zq = b.z[q];
      if (std::abs(zq - zb) <= std::max(tol_min, tol_rel * zb)) f.valid[p] = 1;  // else occluded
    }
  }
  return f;
}

// ---- quaternion -----------------------------------------------------------------------

std::array<double, 4> quaternion_of(const glm::dmat3& r) {
  // r[c][row] (glm); m(i, j) = row i, column j
  auto m = [&](int i, int j) { return r[j][i]; };
  const double tr = m(0, 0) + m(1, 1) + m(2, 2);
  double w, x, y, z;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    w = 0.25 * s, x = (m(2, 1) - m(1, 2)) / s, y = (m(0, 2) - m(2, 0)) / s,
    z = (m(1, 0) - m(0, 1)) / s;
  } else if (m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2)) {
    const double s = std::sqrt(1.0 + m(0, 0) - m(1, 1) - m(2, 2)) * 2;
    w = (m(2, 1) - m(1, 2)) / s, x = 0.25 * s, y = (m(0, 1) + m(1, 0)) / s,
    z = (m(0, 2) + m(2, 0)) / s;
  } else if (m(1, 1) > m(2, 2)) {
    const double s = std::sqrt(1.0 + m(1, 1) - m(0, 0) - m(2, 2)) * 2;
    w = (m(0, 2) - m(2, 0)) / s, x = (m(0, 1) + m(1, 0)) / s, y = 0.25 * s,
    z = (m(1, 2) + m(2, 1)) / s;
  } else {
    const double s = std::sqrt(1.0 + m(2, 2) - m(0, 0) - m(1, 1)) * 2;
    w = (m(1, 0) - m(0, 1)) / s, x = (m(0, 2) + m(2, 0)) / s, y = (m(1, 2) + m(2, 1)) / s,
    z = 0.25 * s;
  }
  const double n = std::sqrt(w * w + x * x + y * y + z * z);
  const double sign = w < 0 ? -1.0 : 1.0;
  return {sign * w / n, sign * x / n, sign * y / n, sign * z / n};
}

}  // namespace sylva::dataset_writers
