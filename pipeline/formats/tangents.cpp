#include "pipeline/formats/tangents.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "pipeline/core/error.h"

namespace sylva {

std::vector<glm::vec4> derive_tangents(std::span<const glm::vec3> positions,
                                       std::span<const glm::vec3> normals,
                                       std::span<const glm::vec2> uvs,
                                       std::span<const uint32_t> indices) {
  const size_t n = positions.size();
  SYLVA_CHECK_EQ(normals.size(), n);
  SYLVA_CHECK_EQ(uvs.size(), n);
  SYLVA_CHECK_EQ(indices.size() % 3, 0u);

  // ---- per-triangle ∂P/∂u (s) and ∂P/∂v (t), summed per vertex
  std::vector<glm::dvec3> s(n, glm::dvec3(0)), t(n, glm::dvec3(0));
  std::vector<uint8_t> covered(n, 0);  // has a triangle with uv area
  for (size_t k = 0; k + 2 < indices.size(); k += 3) {
    const uint32_t i0 = indices[k], i1 = indices[k + 1], i2 = indices[k + 2];
    SYLVA_CHECK(i0 < n && i1 < n && i2 < n);
    const glm::dvec3 p0(positions[i0]), e1 = glm::dvec3(positions[i1]) - p0, e2 = glm::dvec3(positions[i2]) - p0;
    const glm::dvec2 w0(uvs[i0]), d1 = glm::dvec2(uvs[i1]) - w0, d2 = glm::dvec2(uvs[i2]) - w0;
    const double r = d1.x * d2.y - d2.x * d1.y;
    if (!(std::abs(r) > 0) || !std::isfinite(r)) continue;
    const glm::dvec3 sd = (e1 * d2.y - e2 * d1.y) / r, td = (e2 * d1.x - e1 * d2.x) / r;
    if (!std::isfinite(sd.x + sd.y + sd.z + td.x + td.y + td.z)) continue;
    for (uint32_t i : {i0, i1, i2}) s[i] += sd, t[i] += td, covered[i] = 1;
  }

  // ---- vertices whose every triangle has no uv area: their neighbours' sums
  std::vector<glm::dvec3> s2, t2;
  for (size_t k = 0; k + 2 < indices.size(); k += 3) {
    const uint32_t tri[3] = {indices[k], indices[k + 1], indices[k + 2]};
    for (int a = 0; a < 3; ++a) {
      const uint32_t i = tri[a];
      if (covered[i]) continue;
      if (s2.empty()) s2.assign(n, glm::dvec3(0)), t2.assign(n, glm::dvec3(0));
      for (int b = 1; b < 3; ++b) {
        const uint32_t j = tri[(a + b) % 3];
        if (covered[j]) s2[i] += s[j], t2[i] += t[j];
      }
    }
  }

  // ---- orthogonalise against the normal, handedness from ∂P/∂v
  std::vector<glm::vec4> out(n);
  for (size_t i = 0; i < n; ++i) {
    glm::dvec3 nn(normals[i]);
    const double nl = glm::length(nn);
    nn = nl > 0 && std::isfinite(nl) ? nn / nl : glm::dvec3(0, 0, 1);
    const glm::dvec3 si = covered[i] || s2.empty() ? s[i] : s2[i];
    const glm::dvec3 ti = covered[i] || t2.empty() ? t[i] : t2[i];
    glm::dvec3 tan = si - nn * glm::dot(nn, si);
    const double len = glm::length(tan);
    if (len > 1e-12 * glm::length(si) && len > 0 && std::isfinite(len)) {
      tan /= len;
    } else {  // the same fallback as the meshing stage: any unit vector orthogonal to n
      const glm::dvec3 a = std::abs(nn.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
      tan = glm::normalize(glm::cross(nn, a));
    }
    const double w = glm::dot(glm::cross(nn, tan), ti) < 0 ? -1.0 : 1.0;
    out[i] = glm::vec4(glm::vec3(tan), static_cast<float>(w));
  }
  return out;
}

}  // namespace sylva
