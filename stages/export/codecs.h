#pragma once
// Geometry codecs of sylva-export: Draco (KHR_draco_mesh_compression) and meshoptimizer's
// vertex/index codecs (EXT_meshopt_compression). Pure functions of their inputs: the same
// primitive always gives the same bytes, whichever thread encodes it.

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/recipe/export_params.h"

namespace sylva::exporter {

struct DracoPrimitive {
  std::string bytes;            // the Draco bitstream (edgebreaker)
  uint32_t points = 0;          // decoded vertex count
  uint32_t faces = 0;           // decoded triangle count
  std::map<std::string, int> attribute_ids;  // glTF semantic → Draco unique id
};

// Encodes one primitive with the quantisation of `q`. TANGENT (only with `tangents`)
// travels as a generic Draco attribute (any KHR_draco decoder maps it by unique id).
// Throws InternalError when Draco refuses the mesh.
DracoPrimitive draco_encode(const MeshPrimitive& primitive, const DracoParams& q, bool tangents);
// The POSITION bits of a primitive: the fewest within q.position_bits that keep Draco's
// error (half its step, L/(2·(2^b − 1)), L the bounding box's largest side) within
// q.position_error; q.position_bits when that is 0.
int draco_position_bits(const MeshPrimitive& primitive, const DracoParams& q);

// meshoptimizer codecs (bitstream version 0 for vertices, as EXT_meshopt_compression
// defines; the index codec writes its own version byte).
std::string meshopt_encode_vertices(const void* data, size_t count, size_t stride);
std::string meshopt_encode_indices(const uint32_t* indices, size_t count, size_t vertex_count);

// EXT_meshopt_compression filters, applied before meshopt_encode_vertices:
// EXPONENTIAL (`stride` bytes of floats per element, exponent shared per element) and
// QUATERNION (unit quaternions x, y, z, w → 4 × int16, the accessor is normalized SHORT).
std::string meshopt_filter_exp(const float* data, size_t count, size_t stride, int bits);
std::string meshopt_filter_quat(const float* xyzw, size_t count, int bits);
// OCTAHEDRAL: unit vectors (x, y, z, w) → 4 × int8 (bits ≤ 8, stride 4) or 4 × int16
// (stride 8); w (a tangent's handedness) is kept as ±1.
std::string meshopt_filter_oct(const float* xyzw, size_t count, int bits);

}  // namespace sylva::exporter
