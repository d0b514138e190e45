#include "pipeline/formats/mesh_quantize.h"

#include <algorithm>
#include <cmath>

namespace sylva::quant {

void Range::add(double v) {
  if (empty) {
    lo = hi = v;
    empty = false;
  } else {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
}

double Range::max_abs() const { return empty ? 0.0 : std::max(std::abs(lo), std::abs(hi)); }

int64_t steps(double v, int e) { return static_cast<int64_t>(std::round(std::ldexp(v, -e))); }

double snap(double v, int e) { return std::ldexp(std::round(std::ldexp(v, -e)), e); }

bool exact_in_float(std::span<const Range> ranges, int e) {
  const double limit = static_cast<double>(kMaxMagnitude);
  for (const Range& r : ranges) {
    if (r.empty) continue;
    // Doubles throughout: the caller's values may be far off any int64 at this grid.
    if (std::abs(std::round(std::ldexp(r.lo, -e))) > limit ||
        std::abs(std::round(std::ldexp(r.hi, -e))) > limit)
      return false;
  }
  return true;
}

bool fits(std::span<const Range> ranges, int e) {
  if (!exact_in_float(ranges, e)) return false;
  for (const Range& r : ranges) {
    if (r.empty) continue;
    if (std::round(std::ldexp(r.hi, -e)) - std::round(std::ldexp(r.lo, -e)) > static_cast<double>(kMaxSteps))
      return false;
  }
  return true;
}

namespace {
// ⌈log2 x⌉ for x > 0.
int ceil_log2(double x) {
  int k = 0;
  const double m = std::frexp(x, &k);  // x = m·2^k, m in [0.5, 1)
  return m == 0.5 ? k - 1 : k;
}
}  // namespace

int finest_grid(std::span<const Range> ranges) {
  double extent = 0, magnitude = 0;
  for (const Range& r : ranges) {
    if (r.empty) continue;
    extent = std::max(extent, r.hi - r.lo);
    magnitude = std::max(magnitude, r.max_abs());
  }
  const double ratio = std::max(extent / static_cast<double>(kMaxSteps),
                                magnitude / static_cast<double>(kMaxMagnitude));
  if (!(ratio > 0)) return 0;
  int e = std::max(ceil_log2(ratio) - 1, kMinExponent);
  while (!fits(ranges, e)) ++e;
  return e;
}

int uv_grid(std::span<const Range> ranges) { return std::max(finest_grid(ranges), kUvMinExponent); }

int tile_grid(double side, std::span<const Range> ranges) {
  int e = std::max(ceil_log2(4 * side / static_cast<double>(kMaxSteps)), kMinExponent);
  while (!exact_in_float(ranges, e)) ++e;
  return e;
}

}  // namespace sylva::quant
