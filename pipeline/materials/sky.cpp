#include "pipeline/materials/sky.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"

namespace sylva::materials {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
}  // namespace

glm::dvec3 equirect_direction(double u, double v) {
  const double phi = (u - 0.5) * 2.0 * kPi;
  const double theta = (0.5 - v) * kPi;
  return {std::sin(phi) * std::cos(theta), std::sin(theta), -std::cos(phi) * std::cos(theta)};
}

glm::dvec2 equirect_uv(const glm::dvec3& direction) {
  const glm::dvec3 d = glm::normalize(direction);
  return {0.5 + std::atan2(d.x, -d.z) / (2.0 * kPi),
          0.5 - std::asin(std::clamp(d.y, -1.0, 1.0)) / kPi};
}

glm::dvec3 equirect_pixel_direction(int i, int j, int width, int height) {
  return equirect_direction((i + 0.5) / width, (j + 0.5) / height);
}

SunEstimate estimate_sun(const Image& hdri) {
  SYLVA_CHECK(hdri.channels >= 3);
  SYLVA_CHECK(hdri.width >= 3 && hdri.height >= 3);
  const int W = hdri.width, H = hdri.height;
  std::vector<double> lum(static_cast<size_t>(W) * H), hsum(static_cast<size_t>(W) * H);
  auto L = [&](int x, int y) -> double& { return lum[static_cast<size_t>(y) * W + x]; };
  auto S = [&](int x, int y) -> double& { return hsum[static_cast<size_t>(y) * W + x]; };
  parallel_rows(H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      const float* p = hdri.px(x, y);
      // Non-finite or negative texels never win.
      double l = luminance(p[0], p[1], p[2]);
      L(x, y) = std::isfinite(l) && l > 0 ? l : 0.0;
    }
  });
  parallel_rows(H, [&](int y) {
    for (int x = 0; x < W; ++x) S(x, y) = L((x + W - 1) % W, y) + L(x, y) + L((x + 1) % W, y);
  });
  // Per-row maxima in parallel, then an ordered reduction (ties: first in row-major order).
  std::vector<double> row_best(static_cast<size_t>(H), -1.0);
  std::vector<int> row_x(static_cast<size_t>(H), 0);
  parallel_rows(H, [&](int y) {
    double best = -1;
    int bx = 0;
    for (int x = 0; x < W; ++x) {
      double s = S(x, y);
      if (y > 0) s += S(x, y - 1);
      if (y + 1 < H) s += S(x, y + 1);
      if (s > best) best = s, bx = x;
    }
    row_best[static_cast<size_t>(y)] = best;
    row_x[static_cast<size_t>(y)] = bx;
  });
  SunEstimate e;
  double best = -1;
  for (int y = 0; y < H; ++y)
    if (row_best[static_cast<size_t>(y)] > best)
      best = row_best[static_cast<size_t>(y)], e.pixel_y = y, e.pixel_x = row_x[static_cast<size_t>(y)];
  e.luminance = best;
  // Sub-pixel refinement: the centroid of the bright spot around that neighbourhood. Within
  // ρ = 4 pixel heights of its centre, texels brighter than halfway between the window's
  // minimum and maximum luminance are averaged as directions, weighted by their luminance
  // above that threshold times their solid angle (∝ cos θ). A flat-topped (clipped) sun
  // disc then gives its centre, not the first of its equally bright windows.
  const glm::dvec3 centre = equirect_pixel_direction(e.pixel_x, e.pixel_y, W, H);
  const double rho = 4.0 * kPi / H;
  const double cos_rho = std::cos(rho);
  const int rows = static_cast<int>(std::ceil(rho / (kPi / H))) + 1;
  const int y0 = std::max(0, e.pixel_y - rows), y1 = std::min(H - 1, e.pixel_y + rows);
  double lmin = std::numeric_limits<double>::max(), lmax = 0;
  for (int pass = 0; pass < 2; ++pass) {
    glm::dvec3 sum(0);
    const double threshold = lmin + 0.5 * (lmax - lmin);
    for (int y = y0; y <= y1; ++y) {
      const double cos_theta = std::cos((0.5 - (y + 0.5) / H) * kPi);
      for (int x = 0; x < W; ++x) {
        const glm::dvec3 d = equirect_pixel_direction(x, y, W, H);
        if (glm::dot(d, centre) < cos_rho) continue;
        const double l = L(x, y);
        if (pass == 0) {
          lmin = std::min(lmin, l), lmax = std::max(lmax, l);
        } else if (l > threshold) {
          sum += (l - threshold) * cos_theta * d;
        }
      }
    }
    if (pass == 1) e.direction = glm::length(sum) > 0 ? glm::normalize(sum) : centre;
  }
  e.elevation_deg = std::asin(std::clamp(e.direction.y, -1.0, 1.0)) / kDeg;
  e.azimuth_deg = std::atan2(e.direction.x, -e.direction.z) / kDeg;
  return e;
}

SolarPosition solar_position(double solar_time_hours, double latitude_deg, int day_of_year) {
  const double g = 2.0 * kPi * (day_of_year - 1) / 365.0;
  const double decl = 0.006918 - 0.399912 * std::cos(g) + 0.070257 * std::sin(g) -
                      0.006758 * std::cos(2 * g) + 0.000907 * std::sin(2 * g) -
                      0.002697 * std::cos(3 * g) + 0.00148 * std::sin(3 * g);
  const double h = 15.0 * (solar_time_hours - 12.0) * kDeg;
  const double lat = latitude_deg * kDeg;
  const double sin_alt = std::sin(lat) * std::sin(decl) + std::cos(lat) * std::cos(decl) * std::cos(h);
  const double alt = std::asin(std::clamp(sin_alt, -1.0, 1.0));
  const double az = std::atan2(-std::sin(h) * std::cos(decl),
                               std::cos(lat) * std::sin(decl) -
                                   std::sin(lat) * std::cos(decl) * std::cos(h));
  SolarPosition p;
  p.elevation_deg = alt / kDeg;
  p.azimuth_deg = az / kDeg;
  p.direction = {std::sin(az) * std::cos(alt), std::sin(alt), -std::cos(az) * std::cos(alt)};
  return p;
}

namespace {

struct Perez { double A, B, C, D, E; };

double perez(const Perez& p, double cos_theta, double gamma) {
  const double cg = std::cos(gamma);
  return (1.0 + p.A * std::exp(p.B / cos_theta)) * (1.0 + p.C * std::exp(p.D * gamma) + p.E * cg * cg);
}

struct PreethamModel {
  Perez Y, x, y;
  double Yz, xz, yz, theta_s;
  glm::dvec3 sun;

  PreethamModel(double T, const glm::dvec3& sun_dir, double theta_s_) : theta_s(theta_s_), sun(sun_dir) {
    Y = {0.1787 * T - 1.4630, -0.3554 * T + 0.4275, -0.0227 * T + 5.3251, 0.1206 * T - 2.5771,
         -0.0670 * T + 0.3703};
    x = {-0.0193 * T - 0.2592, -0.0665 * T + 0.0008, -0.0004 * T + 0.2125, -0.0641 * T - 0.8989,
         -0.0033 * T + 0.0452};
    y = {-0.0167 * T - 0.2608, -0.0950 * T + 0.0092, -0.0079 * T + 0.2102, -0.0441 * T - 1.6537,
         -0.0109 * T + 0.0529};
    const double chi = (4.0 / 9.0 - T / 120.0) * (kPi - 2.0 * theta_s);
    Yz = (4.0453 * T - 4.9710) * std::tan(chi) - 0.2155 * T + 2.4192;  // kcd/m²
    const double t1 = theta_s, t2 = t1 * t1, t3 = t2 * t1, T2 = T * T;
    xz = T2 * (0.00166 * t3 - 0.00375 * t2 + 0.00209 * t1) +
         T * (-0.02903 * t3 + 0.06377 * t2 - 0.03202 * t1 + 0.00394) +
         (0.11693 * t3 - 0.21196 * t2 + 0.06052 * t1 + 0.25886);
    yz = T2 * (0.00275 * t3 - 0.00610 * t2 + 0.00317 * t1) +
         T * (-0.04214 * t3 + 0.08970 * t2 - 0.04153 * t1 + 0.00516) +
         (0.15346 * t3 - 0.26756 * t2 + 0.06670 * t1 + 0.26688);
  }

  // Linear Rec. 709 radiance (kcd/m² scale) towards direction d (d.y ≥ 0).
  glm::dvec3 radiance(const glm::dvec3& d) const {
    const double cos_theta = std::max(d.y, 0.01);
    const double gamma = std::acos(std::clamp(glm::dot(d, sun), -1.0, 1.0));
    const double Yv = Yz * perez(Y, cos_theta, gamma) / perez(Y, 1.0, theta_s);
    const double xv = xz * perez(x, cos_theta, gamma) / perez(x, 1.0, theta_s);
    const double yv = yz * perez(y, cos_theta, gamma) / perez(y, 1.0, theta_s);
    const double X = xv / yv * Yv, Z = (1.0 - xv - yv) / yv * Yv;
    return {std::max(0.0, 3.2406 * X - 1.5372 * Yv - 0.4986 * Z),
            std::max(0.0, -0.9689 * X + 1.8758 * Yv + 0.0415 * Z),
            std::max(0.0, 0.0557 * X - 0.2040 * Yv + 1.0570 * Z)};
  }
};

}  // namespace

PreethamSky make_preetham_sky(const PreethamOptions& o) {
  SYLVA_CHECK(o.width >= 8 && o.height >= 4);
  SYLVA_CHECK(o.turbidity >= 1.0);
  PreethamSky sky;
  sky.sun_direction = glm::normalize(o.sun_direction);
  const glm::dvec3 sun = sky.sun_direction;
  const double elevation = std::asin(std::clamp(sun.y, -1.0, 1.0));
  // The model is defined for a sun above the horizon: below it, evaluate at the horizon and
  // fade out by −6° (civil twilight).
  const double fade = std::clamp((elevation / kDeg + 6.0) / 6.0, 0.0, 1.0);
  const double theta_s = std::min(kPi / 2 - elevation, kPi / 2);
  const glm::dvec3 model_sun = glm::normalize(glm::dvec3(sun.x, std::max(sun.y, 0.0), sun.z) +
                                              glm::dvec3(0, 1e-9, 0));
  const PreethamModel model(o.turbidity, model_sun, theta_s);
  const double scale = o.luminance_scale * fade;

  // Sun colour: Rayleigh + aerosol transmittance along the optical mass (Preetham App. A).
  const double zen_deg = std::min(theta_s / kDeg, 90.0);
  const double mass = 1.0 / (std::cos(zen_deg * kDeg) + 0.15 * std::pow(93.885 - zen_deg, -1.253));
  const double beta = 0.04608 * o.turbidity - 0.04586;
  const double lambda[3] = {0.680, 0.550, 0.440};  // µm
  for (int c = 0; c < 3; ++c) {
    const double tr = std::exp(-0.008735 * std::pow(lambda[c], -4.08) * mass);
    const double ta = std::exp(-beta * std::pow(lambda[c], -1.3) * mass);
    sky.sun_colour[c] = o.sun_intensity * tr * ta * fade;
  }

  // Ground: albedo × (mean horizon sky radiance + direct sun irradiance / π).
  glm::dvec3 horizon(0);
  for (int k = 0; k < 64; ++k)
    horizon += model.radiance(equirect_direction((k + 0.5) / 64.0, 0.5 - 5.0 / 180.0));
  horizon *= scale / 64.0;
  const glm::dvec3 ground =
      o.ground_albedo * (horizon + sky.sun_colour * std::max(sun.y, 0.0) / kPi);

  // The painted disc is at least 0.75 pixel in radius, so that it always covers some of the
  // 4×4 subsamples of a pixel (a 0.5° sun would vanish between them on a small map).
  const double pixel_angle = 2.0 * kPi / o.width;
  const double radius = std::max(o.sun_radius_deg * kDeg, 0.75 * pixel_angle);
  const double cos_r = std::cos(radius);
  const double disc_solid_angle = 2.0 * kPi * (1.0 - cos_r);
  const glm::dvec3 disc_radiance = sky.sun_colour / disc_solid_angle;
  // Pixels whose centre lies within this angle of the sun get the supersampled disc.
  const double cos_near = std::cos(radius + 1.5 * pixel_angle);

  sky.environment = Image(o.width, o.height, 3);
  parallel_rows(o.height, [&](int j) {
    for (int i = 0; i < o.width; ++i) {
      const glm::dvec3 d = equirect_pixel_direction(i, j, o.width, o.height);
      glm::dvec3 c = d.y >= 0 ? model.radiance(d) * scale : ground;
      if (glm::dot(d, sun) > cos_near) {
        int inside = 0;
        for (int sy = 0; sy < 4; ++sy)
          for (int sx = 0; sx < 4; ++sx) {
            const glm::dvec3 ds = equirect_direction((i + (sx + 0.5) / 4.0) / o.width,
                                                     (j + (sy + 0.5) / 4.0) / o.height);
            if (glm::dot(ds, sun) >= cos_r) ++inside;
          }
        c += disc_radiance * (inside / 16.0);
      }
      float* p = sky.environment.px(i, j);
      p[0] = static_cast<float>(c.x), p[1] = static_cast<float>(c.y), p[2] = static_cast<float>(c.z);
    }
  });
  return sky;
}

}  // namespace sylva::materials
