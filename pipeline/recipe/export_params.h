#pragma once
// Recipe section `export`: the glTF 2.0 forest written by sylva-export (DESIGN.md "Stages").
// Draco quantisation: texcoord 12 bits and tangent 10 are glTF-Transform's defaults; POSITION
// takes the fewest bits (≤ 14, glTF-Transform's) that keep the error within 1 mm per axis,
// NORMAL 8 octahedral bits (glTF-Transform: 10): on the default scene 0.90× the size of
// `gltf-transform draco` of the same forest (tests/bench/export_peers_bench.sh).

#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/params.h"

namespace sylva {

struct DracoParams {
  int position_bits = 14;  // POSITION quantisation (per primitive bounding box): at most
  // POSITION error bound (metres, per axis): a primitive gets the fewest bits ≤ position_bits
  // whose half step L/(2·(2^b − 1)) is within it (L: its bounding box's largest side);
  // 0 = always position_bits
  double position_error = 0.001;
  int normal_bits = 8;     // NORMAL quantisation (octahedral; 8: ≤ 1° as meshopt's int8)
  int texcoord_bits = 12;  // TEXCOORD_0 quantisation
  int tangent_bits = 10;   // TANGENT quantisation (stored as a generic Draco attribute)
  // encoder and decoder speed: 0 = smallest/slowest, 10 = fastest. 6, not glTF-Transform's
  // 5: the same size on the default scene (64.96 vs 64.98 MB; 1 and 3 were larger, 8 is
  // 16 % larger) with 25 % less encoding time
  int speed = 6;

  template <class V> void visit(V& v) {
    v.field("position_bits", position_bits, "POSITION quantisation bits (at most)", params::between(8, 30));
    v.field("position_error", position_error,
            "POSITION error bound in metres (fewer bits where it allows; 0 = position_bits)",
            params::between(0.0, 1.0));
    v.field("normal_bits", normal_bits, "NORMAL quantisation bits", params::between(6, 30));
    v.field("texcoord_bits", texcoord_bits, "TEXCOORD_0 quantisation bits",
            params::between(6, 30));
    v.field("tangent_bits", tangent_bits, "TANGENT quantisation bits", params::between(6, 30));
    v.field("speed", speed, "Draco encoder/decoder speed (0 smallest .. 10 fastest)",
            params::between(0, 10));
  }
};

// Instance streams (TRANSLATION, ROTATION, SCALE, _FEATURE_ID_0) are not geometry, so Draco
// cannot compress them; at forest scale they are most of the file. With `compress` they go
// through EXT_meshopt_compression with its EXPONENTIAL / QUATERNION filters (lossy at the
// bits below) whenever `compression` is not none.
struct InstanceParams {
  bool compress = true;
  int translation_bits = 16;  // mantissa bits shared by x, y, z (16: ~1 mm at ±64 m)
  int rotation_bits = 12;     // quaternion component bits (normalized int16 accessor)
  int scale_bits = 12;        // mantissa bits of the scale vector

  template <class V> void visit(V& v) {
    v.field("compress", compress,
            "compress instance streams with EXT_meshopt_compression (then required)");
    v.field("translation_bits", translation_bits, "TRANSLATION mantissa bits (filter EXPONENTIAL)",
            params::between(8, 24));
    v.field("rotation_bits", rotation_bits, "ROTATION component bits (filter QUATERNION)",
            params::between(4, 16));
    v.field("scale_bits", scale_bits, "SCALE mantissa bits (filter EXPONENTIAL)",
            params::between(4, 24));
  }
};

// Quantisation of compression `meshopt` (KHR_mesh_quantization, as gltfpack writes it).
// Grids are powers of two (pipeline/formats/mesh_quantize.h), absolute (origin 0). The
// mesh files of a dataset are already on such grids (positions 2^-11 m, uvs ≥ 2^-12):
// position_grid -11 and texcoord_grid -12 store them exactly; the defaults snap once more
// to a coarser grid, error ≤ half its step: positions ≤ 2^-10 m (0.98 mm) per axis in
// model units, uvs ≤ 2^-11 (half a texel of a 1024-pixel texture), which makes the default
// scene 1.04× the size of `gltfpack -cc` (whose 14-bit scene grid errs up to 3 mm there)
// instead of 1.18× (tests/bench/export_peers_bench.sh).
struct MeshoptParams {
  // POSITION: uint16 on the grid 2^e m per model (shared by its LODs) or terrain tile,
  // e ≥ position_grid (coarser only when the mesh spans more than 65535 steps)
  int position_grid = -9;
  int normal_bits = 8;     // NORMAL (and TANGENT) octahedral bits: int8 up to 8, else int16
  // TEXCOORD_0: uint16 on a grid 2^e per material and axis (KHR_texture_transform holds
  // the offset and scale), e ≥ texcoord_grid
  int texcoord_grid = -10;

  template <class V> void visit(V& v) {
    v.field("position_grid", position_grid,
            "finest POSITION grid exponent e (2^e m; error ≤ 2^(e-1)); -11 = the mesh files' (exact)",
            params::between(-16, 4));
    v.field("normal_bits", normal_bits, "NORMAL/TANGENT octahedral bits (≤ 8: int8 storage)",
            params::between(4, 16));
    v.field("texcoord_grid", texcoord_grid,
            "finest TEXCOORD_0 grid exponent e (2^e texture units); -12 = the mesh files' (exact)",
            params::between(-16, 0));
  }
};

struct ExportParams {
  // glb: one file (forest.glb, + a one-level tileset with `tiles`); 3dtiles: a stand-alone
  // OGC 3D Tiles 1.1 tileset along the whole quadtree (stages/export/tileset.h)
  std::string format = "glb";
  std::string compression = "draco";  // geometry codec of pooled meshes and terrain tiles
  bool instancing = true;             // EXT_mesh_gpu_instancing; false = one node per instance
  bool lods = true;                   // MSFT_lod chains; false = only LOD 0 is written
  // Screen coverage (fraction of viewport height) down to which LOD i is used; LODs past
  // the end of the list halve the last value.
  std::vector<double> lod_screen_coverage = {0.25, 0.08, 0.02};
  bool metadata = true;  // EXT_instance_features + EXT_structural_metadata per plant
  // TANGENT in the file; false: left out, as glTF 2.0 (§3.7.2.1) lets a client derive it
  // (three.js GLTFLoader then uses screen-space derivatives for the normal maps)
  bool tangents = false;
  // glb: quadtree level of the extra per-tile files (0 = one file only); 3dtiles: level of
  // the tileset's leaves (0 = the scene's page level)
  int tiles = 0;
  // glb only (a 3dtiles export has no global limit): feature ids are float32, exact up to 2^24
  int64_t max_instances = 16'000'000;
  DracoParams draco;
  MeshoptParams meshopt;
  InstanceParams instances;

  template <class V> void visit(V& v) {
    v.field("format", format,
            "glb: one forest.glb | 3dtiles: stand-alone 3D Tiles 1.1 tileset (-o DIR)",
            params::one_of({"glb", "3dtiles"}));
    v.field("compression", compression, "geometry codec: none | draco | meshopt",
            params::one_of({"none", "draco", "meshopt"}));
    v.field("instancing", instancing,
            "EXT_mesh_gpu_instancing (false: expanded nodes for Blender-class importers)");
    v.field("lods", lods, "write MSFT_lod chains (false: LOD 0 only)");
    v.field("lod_screen_coverage", lod_screen_coverage,
            "MSFT_screencoverage per LOD, highest detail first (fraction of screen height)");
    v.field("metadata", metadata,
            "per-plant metadata (EXT_instance_features + EXT_structural_metadata)");
    v.field("tiles", tiles,
            "glb: also write one file per quadtree node at this level (0 = off); 3dtiles: "
            "level of the leaves (0 = the scene's page level)",
            params::between(0, 12));
    v.field("max_instances", max_instances,
            "limit on instances in one glb file (float32 feature ids are exact up to 2^24); "
            "format 3dtiles has no global limit",
            params::between(1, 16'777'216));
    v.field("tangents", tangents,
            "write TANGENT (false: clients derive it from normals and uvs, glTF 2.0 3.7.2.1)");
    v.section("draco", draco, "Draco quantisation and speed");
    v.section("meshopt", meshopt, "KHR_mesh_quantization grids of compression meshopt");
    v.section("instances", instances, "instance stream compression");
  }

  // Constraints across fields; throws InputError.
  void validate() const {
    if (format == "3dtiles" && !instancing)
      throw InputError(SourceLoc{}, "'export.instancing': false is not supported with "
                                    "export.format 3dtiles (tiles place trees with "
                                    "EXT_mesh_gpu_instancing); use format glb for expanded nodes");
    if (format == "glb" && tiles > 8)
      throw InputError(SourceLoc{}, "'export.tiles': at most 8 with format glb, found " +
                                        std::to_string(tiles));
    for (double c : lod_screen_coverage)
      if (!(c > 0 && c <= 1))
        throw InputError(SourceLoc{}, "'export.lod_screen_coverage': every value must be in "
                                      "(0, 1], found " + format_double(c));
    for (size_t i = 1; i < lod_screen_coverage.size(); ++i)
      if (!(lod_screen_coverage[i] < lod_screen_coverage[i - 1]))
        throw InputError(SourceLoc{}, "'export.lod_screen_coverage': values must decrease "
                                      "(highest detail first)");
  }
};

}  // namespace sylva
