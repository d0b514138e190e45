#pragma once
// Small helpers shared by the texture generators (internal to sylva::materials).

#include <algorithm>
#include <cmath>

#include <glm/vec3.hpp>

#include "pipeline/materials/image.h"

namespace sylva::materials {

inline double sq(double x) { return x * x; }
inline double smoothstep(double e0, double e1, double x) {
  double t = std::clamp((x - e0) / (e1 - e0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}
inline glm::dvec3 mix(const glm::dvec3& a, const glm::dvec3& b, double t) {
  return a + (b - a) * t;
}
inline double mix(double a, double b, double t) { return a + (b - a) * t; }
inline double wrap01(double x) { return x - std::floor(x); }
inline glm::dvec3 clamp01(const glm::dvec3& c) {
  return {std::clamp(c.x, 0.0, 1.0), std::clamp(c.y, 0.0, 1.0), std::clamp(c.z, 0.0, 1.0)};
}
inline void set_rgb(Image& img, int x, int y, const glm::dvec3& c) {
  float* p = img.px(x, y);
  p[0] = static_cast<float>(c.x), p[1] = static_cast<float>(c.y), p[2] = static_cast<float>(c.z);
}
inline glm::dvec3 get_rgb(const Image& img, int x, int y) {
  const float* p = img.px(x, y);
  return {p[0], p[1], p[2]};
}

}  // namespace sylva::materials
