#pragma once
// The scene's full-precision binary records (FORMATS.md "Scene"), shared by the version-1
// single file (scene.cpp) and the version-2 pages (paged.cpp) so the two never disagree.
// Internal to sylva::scene.

#include "pipeline/formats/binary_io.h"
#include "pipeline/scene/scene.h"

namespace sylva::scene::records {

inline constexpr size_t kTreeBytes = 84;   // u32, u32, 3 f64, 4 f64, f64, 3 f32
inline constexpr size_t kCoverBytes = 48;  // u32, u32, 3 f32, 4 f32, 3 f32
inline constexpr size_t kAabbBytes = 48;

inline void put_aabb(bin::Writer& w, const Aabb& b) {
  for (int a = 0; a < 3; ++a) w.f64(b.min[a]);
  for (int a = 0; a < 3; ++a) w.f64(b.max[a]);
}
inline Aabb get_aabb(bin::Reader& r) {
  Aabb b;
  for (int a = 0; a < 3; ++a) b.min[a] = r.f64();
  for (int a = 0; a < 3; ++a) b.max[a] = r.f64();
  return b;
}

inline void put_tree(bin::Writer& w, const TreeInstance& t) {
  w.u32(t.model), w.u32(t.plant_id);
  for (int a = 0; a < 3; ++a) w.f64(t.position[a]);
  w.f64(t.rotation.w), w.f64(t.rotation.x), w.f64(t.rotation.y), w.f64(t.rotation.z);
  w.f64(t.scale);
  w.f32(t.age), w.f32(t.height), w.f32(t.crown_radius);
}
inline TreeInstance get_tree(bin::Reader& r) {
  TreeInstance t;
  t.model = r.u32(), t.plant_id = r.u32();
  for (int a = 0; a < 3; ++a) t.position[a] = r.f64();
  t.rotation.w = r.f64(), t.rotation.x = r.f64(), t.rotation.y = r.f64(), t.rotation.z = r.f64();
  t.scale = r.f64();
  t.age = r.f32(), t.height = r.f32(), t.crown_radius = r.f32();
  return t;
}

inline void put_cover(bin::Writer& w, const CoverInstance& c) {
  w.u32(c.model), w.u32(c.id);
  for (int a = 0; a < 3; ++a) w.f32(c.position[a]);
  for (int a = 0; a < 4; ++a) w.f32(c.rotation[a]);
  for (int a = 0; a < 3; ++a) w.f32(c.scale[a]);
}
inline CoverInstance get_cover(bin::Reader& r) {
  CoverInstance c;
  c.model = r.u32(), c.id = r.u32();
  for (int a = 0; a < 3; ++a) c.position[a] = r.f32();
  for (int a = 0; a < 4; ++a) c.rotation[a] = r.f32();
  for (int a = 0; a < 3; ++a) c.scale[a] = r.f32();
  return c;
}

// Pooled model fields shared by v1 and v2 (v2 adds each LOD's stamp after its path).
inline void put_model_head(bin::Writer& w, const PooledModel& m) {
  w.u8(static_cast<uint8_t>(m.kind));
  w.str(m.name);
  w.str(m.species);
  w.u32(static_cast<uint32_t>(m.growth_stage));
  w.u32(static_cast<uint32_t>(m.variant));
}
inline void get_model_head(bin::Reader& r, PooledModel& m) {
  uint8_t kind = r.u8();
  if (kind > 1) r.fail("unknown model kind " + std::to_string(kind));
  m.kind = static_cast<ModelKind>(kind);
  m.name = r.str();
  m.species = r.str();
  m.growth_stage = static_cast<int32_t>(r.u32());
  m.variant = static_cast<int32_t>(r.u32());
}

}  // namespace sylva::scene::records
