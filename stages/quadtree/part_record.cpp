#include "stages/quadtree/streamed.h"

// The part record's codec alone (FORMATS.md "Scene parts"), with nothing but the binary
// layout: the fuzz target tests/fuzz/fuzz_parts.cpp compiles it in.
#include "pipeline/core/error.h"
#include "pipeline/formats/binary_io.h"

namespace sylva::quadtree {

using scene::Aabb;

namespace {

void put_box(bin::Writer& w, const Aabb& b) {
  for (int a = 0; a < 3; ++a) w.f64(b.min[a]);
  for (int a = 0; a < 3; ++a) w.f64(b.max[a]);
}
Aabb get_box(bin::Reader& r) {
  Aabb b;
  for (int a = 0; a < 3; ++a) b.min[a] = r.f64();
  for (int a = 0; a < 3; ++a) b.max[a] = r.f64();
  return b;
}

}  // namespace

std::string encode_part_record(const PartRecord& r) {
  SYLVA_CHECK_EQ(r.counts.size(), r.bounds.size());
  bin::Writer w;
  bin::write_header(w, kPartMagic, kPartVersion);
  w.u32(r.part), w.u32(r.parts);
  w.u64(r.key);
  w.u64(static_cast<uint64_t>(r.row0)), w.u64(static_cast<uint64_t>(r.row1));
  w.u64(static_cast<uint64_t>(r.leaf_row0)), w.u64(static_cast<uint64_t>(r.leaf_row1)),
      w.u64(static_cast<uint64_t>(r.leaf_side));
  w.u64(r.counts.size());
  for (size_t k = 0; k < r.counts.size(); ++k) {
    w.u64(r.counts[k]);
    put_box(w, r.bounds[k]);
  }
  w.u64(r.pages.size());
  for (const auto& p : r.pages) {
    w.u32(p.node);
    w.str(p.file);
    w.u64(p.bytes), w.u64(p.checksum);
  }
  bin::append_checksum(w);
  return w.take();
}

PartRecord decode_part_record(std::string_view bytes, const std::string& name) {
  bin::Reader r(bin::verify_checksum(bytes, name), name);
  bin::read_header(r, kPartMagic, "scene part record", kPartVersion);
  PartRecord p;
  p.part = r.u32(), p.parts = r.u32();
  p.key = r.u64();
  p.row0 = static_cast<int64_t>(r.u64()), p.row1 = static_cast<int64_t>(r.u64());
  p.leaf_row0 = static_cast<int64_t>(r.u64()), p.leaf_row1 = static_cast<int64_t>(r.u64());
  p.leaf_side = static_cast<int64_t>(r.u64());
  if (p.parts == 0 || p.part >= p.parts || p.row0 < 0 || p.row1 < p.row0 || p.leaf_row0 < 0 ||
      p.leaf_row1 < p.leaf_row0 || p.leaf_side < 1 || p.leaf_side > (int64_t{1} << scene::kMaxSceneDepth))
    r.fail("inconsistent part, row or leaf numbers");
  const uint64_t n = r.u64();
  if (n > r.remaining() / 56) r.fail("truncated: " + std::to_string(n) + " leaves do not fit");
  p.counts.resize(n), p.bounds.resize(n);
  for (uint64_t k = 0; k < n; ++k) {
    p.counts[k] = r.u64();
    p.bounds[k] = get_box(r);
  }
  const uint64_t np = r.u64();
  if (np > r.remaining() / 24) r.fail("truncated: " + std::to_string(np) + " pages do not fit");
  p.pages.resize(np);
  for (auto& pg : p.pages) {
    pg.node = r.u32();
    pg.file = r.str(256);
    pg.bytes = r.u64(), pg.checksum = r.u64();
  }
  if (r.remaining() != 0) r.fail(std::to_string(r.remaining()) + " unexpected trailing bytes");
  return p;
}

}  // namespace sylva::quadtree
