#include "stages/terrain/tile_parts.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/formats/binary_io.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/terrain/ground_cover.h"

namespace sylva::terrain {

namespace fs = std::filesystem;

namespace {

constexpr char kRecordName[] = "part.sylvatiles";

std::string part_name(int part, int parts) {
  return "part-" + std::to_string(part) + "-of-" + std::to_string(parts);
}

using TileRef = TilePartRecord::Tile;

}  // namespace

void tile_part_range(int part, int parts, int64_t nodes, int64_t& first, int64_t& end) {
  SYLVA_CHECK(parts >= 1 && part >= 0 && part < parts && parts <= nodes);
  first = nodes * part / parts;
  end = nodes * (part + 1) / parts;
}

uint64_t tile_parts_key(const TerrainParams& p, uint64_t seed, int parts, int64_t nodes) {
  bin::Writer w;
  const Hash128 h = cover_params_hash(p);  // every terrain parameter (store_instances aside)
  w.raw(&h, sizeof h);
  w.u64(seed);
  w.u32(static_cast<uint32_t>(parts));
  w.u64(static_cast<uint64_t>(nodes));
  return hash64(w.take());
}

void write_tile_part(const TileBuilder& tiles, int part, int parts, const fs::path& parts_dir, uint64_t key) {
  const QuadtreeGrid& grid = tiles.grid();
  int64_t first = 0, end = 0;
  tile_part_range(part, parts, grid.node_count(), first, end);
  const fs::path final_dir = parts_dir / part_name(part, parts);
  struct TempFolder {
    fs::path path;
    ~TempFolder() {
      std::error_code e;
      if (!path.empty()) fs::remove_all(path, e);
    }
  } temp{fs::path(final_dir.string() + ".tmp-" + std::to_string(::getpid()))};
  std::error_code ec;
  fs::remove_all(temp.path, ec);
  fs::create_directories(temp.path, ec);
  if (ec) throw IoError("cannot create '" + temp.path.string() + "': " + ec.message());
  std::vector<TileRef> refs(static_cast<size_t>(end - first));
  tbb::parallel_for(tbb::blocked_range<int64_t>(first, end, 1), [&](const tbb::blocked_range<int64_t>& r) {
    for (int64_t k = r.begin(); k < r.end(); ++k) {
      const TileKey tile = grid.key(k);
      const Mesh m = tiles.build(tile);
      const fs::path file = temp.path / fs::path(dataset::tile_mesh_name(tile.name())).filename();
      write_mesh_glb(file, m);
      const std::string bytes = read_file(file);
      refs[static_cast<size_t>(k - first)] = {static_cast<int64_t>(m.triangle_count()), bytes.size(), hash64(bytes)};
    }
  });
  TilePartRecord rec;
  rec.part = static_cast<uint32_t>(part), rec.parts = static_cast<uint32_t>(parts);
  rec.key = key;
  rec.first = static_cast<uint64_t>(first), rec.end = static_cast<uint64_t>(end);
  rec.tiles = std::move(refs);
  write_file_atomic(temp.path / kRecordName, encode_tile_part_record(rec));
  if (fs::exists(final_dir, ec)) {
    const fs::path aside = final_dir.string() + ".old.tmp-" + std::to_string(::getpid());
    fs::rename(final_dir, aside, ec);
    if (ec) throw IoError("cannot move '" + final_dir.string() + "' aside: " + ec.message());
    fs::remove_all(aside, ec);
  }
  fs::rename(temp.path, final_dir, ec);
  if (ec) throw IoError("cannot rename '" + temp.path.string() + "' to '" + final_dir.string() + "': " + ec.message());
  temp.path.clear();
  log::info("terrain: wrote part ", part, " of ", parts, " (tiles ", first, "..", end - 1, " of ", grid.node_count(),
            ") into ", final_dir.string());
}

void adopt_tile_parts(const QuadtreeGrid& grid, int parts, const fs::path& parts_dir, uint64_t key, const fs::path& out,
                      std::vector<int64_t>& tile_tris) {
  const int64_t nodes = grid.node_count();
  if (parts < 1 || parts > nodes)
    throw InputError(SourceLoc{"SYLVA_TERRAIN_PARTS"}, "expected 1 to " + std::to_string(nodes) + " parts, found " +
                                                           std::to_string(parts));
  tile_tris.assign(static_cast<size_t>(nodes), 0);
  for (int part = 0; part < parts; ++part) {
    const fs::path dir = parts_dir / part_name(part, parts);
    const fs::path file = dir / kRecordName;
    std::error_code ec;
    if (!fs::is_regular_file(file, ec))
      throw IoError("terrain part " + std::to_string(part) + " of " + std::to_string(parts) + " is missing ('" +
                    file.string() + "'); run its task again (sylva farm resume)");
    int64_t first = 0, end = 0;
    tile_part_range(part, parts, nodes, first, end);
    TilePartRecord rec;
    try {
      rec = decode_tile_part_record(read_file(file), file.string());
    } catch (const InputError& e) {
      throw IoError(std::string("terrain part record unreadable: ") + e.what() + "; run its task again");
    }
    if (rec.part != static_cast<uint32_t>(part) || rec.parts != static_cast<uint32_t>(parts) || rec.key != key ||
        rec.first != static_cast<uint64_t>(first) || rec.end != static_cast<uint64_t>(end))
      throw IoError("terrain part '" + file.string() + "' was made from other inputs (terrain parameters, seed " +
                    "or part count changed since); run its task again");
    const std::vector<TileRef>& refs = rec.tiles;
    tbb::parallel_for(tbb::blocked_range<int64_t>(first, end, 1), [&](const tbb::blocked_range<int64_t>& rg) {
      for (int64_t t = rg.begin(); t < rg.end(); ++t) {
        const TileRef& ref = refs[static_cast<size_t>(t - first)];
        const std::string name = fs::path(dataset::tile_mesh_name(grid.key(t).name())).filename().string();
        const fs::path src = dir / name, dst = out / dataset::kTilesDir / name;
        std::error_code e2;
        if (!fs::is_regular_file(src, e2) || fs::file_size(src, e2) != ref.bytes || hash64(read_file(src)) != ref.hash)
          throw IoError("terrain tile '" + src.string() + "' is missing or differs from its part's record; run the "
                        "part's task again");
        // Linked under a temporary name, then renamed over: never a half-written tile.
        AtomicPath tmp(dst);
        fs::create_hard_link(src, tmp.temp(), e2);
        if (e2) {
          fs::copy_file(src, tmp.temp(), fs::copy_options::overwrite_existing, e2);
          if (e2) throw IoError("cannot copy '" + src.string() + "': " + e2.message());
        }
        tmp.commit();
        tile_tris[static_cast<size_t>(t)] = ref.triangles;
      }
    });
  }
}

}  // namespace sylva::terrain
