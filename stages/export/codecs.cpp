#include "stages/export/codecs.h"

#include <glm/common.hpp>

#include <draco/compression/encode.h>
#include <draco/compression/expert_encode.h>
#include <draco/mesh/mesh.h>
#include <meshoptimizer.h>

#include <algorithm>
#include <cmath>
#include <mutex>

#include "pipeline/core/error.h"

namespace sylva::exporter {
namespace {

int add_float_attribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, int components,
                        const float* data, size_t count) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<int8_t>(components), draco::DT_FLOAT32, false,
          static_cast<int64_t>(sizeof(float) * static_cast<size_t>(components)), 0);
  const int id = mesh.AddAttribute(ga, /*identity_mapping=*/true, static_cast<uint32_t>(count));
  SYLVA_CHECK(id >= 0);
  mesh.attribute(id)->buffer()->Write(0, data, sizeof(float) * static_cast<size_t>(components) * count);
  return id;
}

}  // namespace

int draco_position_bits(const MeshPrimitive& p, const DracoParams& q) {
  if (!(q.position_error > 0) || p.positions.empty()) return q.position_bits;
  glm::dvec3 lo(p.positions[0]), hi(p.positions[0]);
  for (const glm::vec3& v : p.positions) lo = glm::min(lo, glm::dvec3(v)), hi = glm::max(hi, glm::dvec3(v));
  const double side = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  // Draco's step is side / (2^b - 1); its error at most half of it
  int bits = 1;
  while (bits < q.position_bits && side / (2.0 * (std::ldexp(1.0, bits) - 1.0)) > q.position_error) ++bits;
  return bits;
}

DracoPrimitive draco_encode(const MeshPrimitive& p, const DracoParams& q, bool tangents) {
  const size_t nv = p.positions.size();
  draco::Mesh mesh;
  mesh.set_num_points(static_cast<uint32_t>(nv));
  mesh.SetNumFaces(p.indices.size() / 3);
  for (size_t f = 0; f < p.indices.size() / 3; ++f) {
    draco::Mesh::Face face;
    for (int c = 0; c < 3; ++c) face[c] = draco::PointIndex(p.indices[3 * f + static_cast<size_t>(c)]);
    mesh.SetFace(draco::FaceIndex(static_cast<uint32_t>(f)), face);
  }
  struct Slot { const char* semantic; int id; int bits; };
  std::vector<Slot> slots;
  slots.push_back({"POSITION",
                   add_float_attribute(mesh, draco::GeometryAttribute::POSITION, 3,
                                       &p.positions[0].x, nv),
                   draco_position_bits(p, q)});
  if (!p.normals.empty())
    slots.push_back({"NORMAL",
                     add_float_attribute(mesh, draco::GeometryAttribute::NORMAL, 3,
                                         &p.normals[0].x, nv),
                     q.normal_bits});
  if (!p.uvs.empty())
    slots.push_back({"TEXCOORD_0",
                     add_float_attribute(mesh, draco::GeometryAttribute::TEX_COORD, 2,
                                         &p.uvs[0].x, nv),
                     q.texcoord_bits});
  if (tangents && !p.tangents.empty())
    slots.push_back({"TANGENT",
                     add_float_attribute(mesh, draco::GeometryAttribute::GENERIC, 4,
                                         &p.tangents[0].x, nv),
                     q.tangent_bits});

  draco::ExpertEncoder encoder(mesh);
  for (const Slot& s : slots) encoder.SetAttributeQuantization(s.id, s.bits);
  encoder.SetSpeedOptions(q.speed, q.speed);
  encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  encoder.SetTrackEncodedProperties(true);
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeToBuffer(&buffer);
  if (!status.ok())
    throw InternalError("Draco could not encode a primitive of " + std::to_string(nv) +
                        " vertices: " + status.error_msg_string());
  DracoPrimitive out;
  out.bytes.assign(buffer.data(), buffer.size());
  out.points = static_cast<uint32_t>(encoder.num_encoded_points());
  out.faces = static_cast<uint32_t>(encoder.num_encoded_faces());
  for (const Slot& s : slots)
    out.attribute_ids[s.semantic] = static_cast<int>(mesh.attribute(s.id)->unique_id());
  return out;
}

std::string meshopt_encode_vertices(const void* data, size_t count, size_t stride) {
  std::string out(meshopt_encodeVertexBufferBound(count, stride), '\0');
  const size_t n = meshopt_encodeVertexBuffer(reinterpret_cast<unsigned char*>(out.data()),
                                              out.size(), data, count, stride);
  SYLVA_CHECK(n > 0);
  out.resize(n);
  return out;
}

std::string meshopt_encode_indices(const uint32_t* indices, size_t count, size_t vertex_count) {
  // The encoder defaults to index codec version 0; version 1 (header 0xe1, allowed by
  // EXT_meshopt_compression's TRIANGLES mode) is smaller. Global state: set once, to the
  // same value the mesh files' writer sets.
  static std::once_flag once;
  std::call_once(once, [] { meshopt_encodeIndexVersion(1); });
  std::string out(meshopt_encodeIndexBufferBound(count, vertex_count), '\0');
  const size_t n = meshopt_encodeIndexBuffer(reinterpret_cast<unsigned char*>(out.data()),
                                             out.size(), indices, count);
  SYLVA_CHECK(n > 0);
  out.resize(n);
  return out;
}

std::string meshopt_filter_exp(const float* data, size_t count, size_t stride, int bits) {
  std::string out(count * stride, '\0');
  meshopt_encodeFilterExp(out.data(), count, stride, bits, data);
  return out;
}

std::string meshopt_filter_quat(const float* xyzw, size_t count, int bits) {
  std::string out(count * 8, '\0');
  meshopt_encodeFilterQuat(out.data(), count, 8, bits, xyzw);
  return out;
}

std::string meshopt_filter_oct(const float* xyzw, size_t count, int bits) {
  const size_t stride = bits <= 8 ? 4 : 8;
  std::string out(count * stride, '\0');
  meshopt_encodeFilterOct(out.data(), count, stride, bits, xyzw);
  return out;
}

}  // namespace sylva::exporter
