#pragma once
// Tangent frames derived from a triangle mesh's positions, normals and texture coordinates:
// what the mesh reader returns instead of storing tangents (mesh .glb version 2).
//
// Per-triangle accumulation (Lengyel, "Computing Tangent Space Basis Vectors for an
// Arbitrary Mesh", 2001): every triangle adds its ∂P/∂u and ∂P/∂v to its three vertices;
// a vertex's tangent is the sum of ∂P/∂u orthogonalised against its normal (Gram–Schmidt),
// and w = +1 when cross(N, T) points along the summed ∂P/∂v, −1 otherwise (glTF:
// bitangent = cross(N, T)·w). Triangles with no uv area (a skirt strip whose rows share
// their uvs, a zero-length cap) add nothing; a vertex all of whose triangles are such takes
// the sums of its triangles' other vertices instead; a vertex with nothing at all gets any
// unit vector orthogonal to its normal, w = +1. Smooth across shared vertices only: a seam
// that duplicates vertices stays a seam.
//
// Thread-safe: pure function. O(vertices + triangles), double accumulation.

#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

namespace sylva {

// One tangent (xyz unit, orthogonal to the normal; w = ±1) per vertex. Sizes: normals and
// uvs as many as positions, indices a triangle list of indices < positions.size().
std::vector<glm::vec4> derive_tangents(std::span<const glm::vec3> positions,
                                       std::span<const glm::vec3> normals,
                                       std::span<const glm::vec2> uvs,
                                       std::span<const uint32_t> indices);

}  // namespace sylva
