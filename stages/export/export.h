#pragma once
// sylva-export: the forest as one glTF 2.0 binary (DESIGN.md "Stages").
//
//   pooled meshes   one glTF mesh per model LOD, encoded once: KHR_draco_mesh_compression
//                   (default), EXT_meshopt_compression, or plain float32 accessors
//   placement       one node per instance group with EXT_mesh_gpu_instancing (TRANSLATION,
//                   ROTATION, SCALE; used, not required), or one node per instance
//   LOD             MSFT_lod on the group node; the lower LODs are nodes outside the scene
//                   graph that share the instance accessors; extras.MSFT_screencoverage
//   metadata        EXT_instance_features (_FEATURE_ID_0 per instance) into the
//                   EXT_structural_metadata property table `plants`; expanded nodes also
//                   carry the same facts in extras
//   provenance      asset.generator "sylva <version> sylva-export recipe <hash>"
//
// The output bytes are a function of the scene and the parameters only: meshes are encoded
// in parallel and assembled in scene order, so any --threads gives byte-identical files.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/recipe/export_params.h"
#include "stages/export/export_scene.h"

namespace sylva::exporter {

struct ExportStats {
  size_t bytes = 0;
  size_t meshes = 0;           // glTF meshes written (model LODs + terrain tiles)
  size_t instanced_nodes = 0;  // nodes with EXT_mesh_gpu_instancing
  size_t instances = 0;        // every placed instance
  size_t plants = 0;           // instances of tree models
  size_t ground_cover = 0;     // instances of ground-cover models
  double encode_seconds = 0;   // geometry codec time (wall clock)
  double total_seconds = 0;    // encode + assembly
};

// The whole scene as .glb bytes.
std::string export_glb(const ExportScene& scene, const ExportParams& params,
                       ExportStats* stats = nullptr);

// One file of a tiled export: `path` is relative to the folder of forest.glb.
struct TileFile {
  int level = 0, x = 0, y = 0;
  std::string path;  // "tiles/<level>/<x>/<y>.glb"
  std::string bytes;
  size_t instances = 0;
};
struct TiledExport {
  std::vector<TileFile> tiles;  // non-empty quadtree nodes at params.tiles, in (y, x) order
  std::string tileset_json;     // 3D Tiles 1.1 tileset (explicit quadtree, content at leaves)
};
// Splits the scene over a 2^L × 2^L grid of the scene bounds (x, z) at L = params.tiles;
// pooled meshes are encoded once and written into every tile that uses them.
TiledExport export_tiles(const ExportScene& scene, const ExportParams& params);

// ---- content of a 3D Tiles tileset (stages/export/tileset.h) ---------------------------
// Every model LOD and texture of a scene encoded once into one buffer, the mesh library
// (meshes.bin), that the glTF of every tile references as an external buffer (buffer 1,
// by uri); a tile's own BIN chunk holds only its instance streams, metadata and terrain.
class TileEncoder {
 public:
  // `models`: the pooled models and materials (groups and terrain are ignored).
  TileEncoder(const ExportScene& models, const ExportParams& params);
  ~TileEncoder();
  TileEncoder(const TileEncoder&) = delete;
  TileEncoder& operator=(const TileEncoder&) = delete;
  const std::string& library() const;  // the bytes of meshes.bin
  double encode_seconds() const;
  // The .glb of one tile: `content`'s groups (model indices into the constructor's scene,
  // usually with InstanceGroup::lod set) and terrain. `library_uri`: meshes.bin relative to
  // the tile's file; `extras`: added to asset.extras (string values). No instance limit
  // but float32 feature ids per tile (LimitError past 2^24 trees in one tile).
  std::string encode(const ExportScene& content, const std::string& library_uri,
                     const std::map<std::string, std::string>& extras,
                     ExportStats* stats = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Writes `out` (forest.glb) and, with params.tiles > 0, tileset.json + tiles/ beside it.
// Every file is written atomically; nothing is written when the scene is invalid. The
// outputs of an earlier 3dtiles export in the same folder are removed (see
// remove_outputs_of_other_format).
ExportStats write_export(const ExportScene& scene, const ExportParams& params,
                         const std::filesystem::path& out);

// Switching export.format must not leave the other format's files behind (a client would
// open a stale tileset beside a new forest.glb, or the reverse). Removes from `dir` what an
// earlier Sylva export of the other format wrote, recognised by its own header, never a
// file of someone else:
//   keep "glb":     a tileset.json whose asset.generator is Sylva's, the tile files it
//                   names (then empty folders), and the mesh library it names (meshes.bin);
//                   the glb export writes its own tileset and tiles again when it has tiles
//   keep "3dtiles": forest.glb when its asset.generator is sylva-export's
// Call after the new outputs are complete (a killed run keeps a consistent folder).
void remove_outputs_of_other_format(const std::filesystem::path& dir, const std::string& keep);

}  // namespace sylva::exporter
