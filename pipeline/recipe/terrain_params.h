#pragma once
// Recipe section `terrain`: the noise heightmap, its quadtree of tile meshes and the ground
// cover (sylva-terrain). Units: metres, radians where an angle appears, y up; the terrain
// covers the square [-width/2, width/2]² centred at the origin (forestgenerator.md §6).
//
// Defaults are the reference implementation's (forestgenerator.md §2.2, §2.5, §6) except the
// default scene: width 100, depth 4. The ground-cover base densities d₀ are fixed constants
// of the paper's formula n_I = d₀·ρ·w²/n_T (below), not parameters.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "pipeline/core/params.h"

namespace sylva {

// Hard limits (documented in --help through the constraints below).
inline constexpr int kMaxTerrainDepth = 10;         // 4^10 ≈ 1 M leaf tiles
inline constexpr int kMaxTileVertices = 4097;       // vertices per tile side
inline constexpr int kMaxTextureScale = 16;

// Base densities d₀ of the seed paper (instances per m² before × density), §2.5.
inline constexpr double kBillboardBaseDensity = 2.30;
inline constexpr double kTwigBaseDensity = 0.04;
inline constexpr double kFallenLeafBaseDensity = 1.30;
inline constexpr double kModelBaseDensity = 0.02;

struct TerrainNoiseParams {
  int octaves = 8;
  double frequency = 0.01;      // cycles per metre of the first octave
  double lacunarity = 2.0;
  double gain = 0.5;            // FBm persistence
  double vertical_scale = 3.0;  // heights ≈ ±vertical_scale metres
  double x_scale = 1.0;         // x is divided by this before sampling
  double z_scale = 1.0;         // z is divided by this before sampling

  template <class V> void visit(V& v) {
    v.field("octaves", octaves, "FBm octaves of the 2D simplex noise", params::between(1, 16));
    v.field("frequency", frequency, "frequency of the first octave (1/m)",
            params::greater_than(0));
    v.field("lacunarity", lacunarity, "frequency multiplier per octave", params::greater_than(0));
    v.field("gain", gain, "amplitude multiplier per octave (persistence)",
            params::greater_than(0));
    v.field("vertical_scale", vertical_scale, "height multiplier (m); heights ≈ ±this",
            params::at_least(0));
    v.field("x_scale", x_scale, "x is divided by this before sampling the noise",
            params::greater_than(0));
    v.field("z_scale", z_scale, "z is divided by this before sampling the noise",
            params::greater_than(0));
  }
};

struct TerrainTileParams {
  int leaf_vertices = 65;           // per side of a depth-D tile
  std::vector<double> vertices;     // per level 0..D (empty: leaf_vertices at every level)
  double skirt_margin = 0.05;       // m added to the computed skirt depth
  double max_vertices = 50e6;       // all tiles of all levels together, skirts included

  template <class V> void visit(V& v) {
    v.field("leaf_vertices", leaf_vertices,
            "vertices per side of a leaf (depth-D) tile; the heightmap has 2^D·(n-1)+1 samples "
            "per side",
            params::between(2, kMaxTileVertices));
    v.field("vertices", vertices,
            "vertices per tile side for each level 0..D (D+1 entries; empty = leaf_vertices "
            "everywhere, so a level-d tile is 2^(D-d) times coarser). n-1 must divide "
            "2^(D-d)·(leaf_vertices-1) so every level samples the heightmap grid");
    v.field("skirt_margin", skirt_margin,
            "metres added to the skirt depth computed from the largest level-to-level height "
            "difference",
            params::at_least(0));
    v.field("max_vertices", max_vertices,
            "limit on the vertices of all tiles together (exit code 4 beyond it)",
            params::between(1, 4e9));
  }
};

// A crossed-billboard plant (grass, ferns).
struct BillboardParams {
  int boards = 4;                  // N boards in the high LOD
  double x_scale = 1.0;            // board width (m, before scale)
  double y_scale = 0.35;           // board height (m, before scale)
  double density = 20.0;           // ρ
  double scale = 0.7;
  std::array<double, 2> scale_factor{0.75, 1.2};
  double y_offset = 0.0;
  double pitch_variability = 0.1;

  template <class V> void visit(V& v) {
    v.field("boards", boards, "boards of the high LOD (each tilted, turned by iπ/N)",
            params::between(1, 64));
    v.field("x_scale", x_scale, "board width in model units", params::greater_than(0));
    v.field("y_scale", y_scale, "board height in model units", params::greater_than(0));
    v.field("density", density, "ρ in n_I = 2.30·ρ·w²/n_billboards (0 = none)",
            params::at_least(0));
    v.field("scale", scale, "model units to metres", params::greater_than(0));
    v.field("scale_factor", scale_factor, "[min, max) of the random per-instance scale factor");
    v.field("y_offset", y_offset, "metres added to the terrain height");
    v.field("pitch_variability", pitch_variability,
            "tilt = U·π·this about a random horizontal axis", params::between(0, 1));
  }
};

struct FallenLeafParams {
  double density = 1.0;
  double scale = 0.7;
  std::array<double, 2> scale_factor{0.75, 1.2};
  double y_offset = 0.0;
  double pitch_variability = 0.1;
  double length = 0.2;   // leaf quad length (model units)
  double width = 0.14;   // leaf quad width (model units)
  double lift = 0.01;    // quad height above the instance origin (model units)

  template <class V> void visit(V& v) {
    v.field("density", density, "ρ in n_I = 1.30·ρ·w² (0 = none)", params::at_least(0));
    v.field("scale", scale, "model units to metres", params::greater_than(0));
    v.field("scale_factor", scale_factor, "[min, max) of the random per-instance scale factor");
    v.field("y_offset", y_offset, "metres added to the terrain height");
    v.field("pitch_variability", pitch_variability,
            "tilt = U·π·this about a random horizontal axis", params::between(0, 1));
    v.field("length", length, "leaf quad length (model units)", params::greater_than(0));
    v.field("width", width, "leaf quad width (model units)", params::greater_than(0));
    v.field("lift", lift, "height of the quad above the instance origin (model units)",
            params::at_least(0));
  }
};

struct TwigParams {
  double density = 1.0;
  int types_per_tile = 2;  // distinct twig models used in one leaf tile
  double scale = 0.05;      // for twig meshes in model units (sylva-mesh writes metres)
  std::array<double, 2> scale_factor{0.75, 1.2};
  double y_offset = 0.0;    // the reference's 0.1 lifted its axis-centred twig; ours rests on its lowest point
  double pitch_variability = 0.1;
  std::string lay_flat = "auto";  // rotate π/2 about x: auto = when taller than long
  bool required = false;   // true: running without --twig-model is an input error

  template <class V> void visit(V& v) {
    v.field("density", density, "ρ in n_I = 0.04·ρ·w² (0 = none)", params::at_least(0));
    v.field("types_per_tile", types_per_tile, "distinct twig models per leaf tile",
            params::between(1, 1024));
    v.field("scale", scale,
            "model units to metres, applied to twig meshes not marked extras.units = metres "
            "(sylva-mesh output already is)",
            params::greater_than(0));
    v.field("scale_factor", scale_factor, "[min, max) of the random per-instance scale factor");
    v.field("y_offset", y_offset,
            "metres added to the terrain height (the twig mesh is shifted to rest on its lowest "
            "point)");
    v.field("pitch_variability", pitch_variability,
            "tilt = U·π·this about a random horizontal axis", params::between(0, 1));
    v.field("lay_flat", lay_flat,
            "rotate twig meshes π/2 about x to lie flat: auto = when the mesh is taller than it "
            "is long (sylva-mesh's twig.yaml already lays them flat with ground_rotation 90)",
            params::one_of({"auto", "always", "never"}));
    v.field("required", required,
            "fail (exit 2) when twigs are asked for (density > 0) but no --twig-model is given");
  }
};

// An external model (rocks, logs) imported with Assimp.
struct ExternalModelParams {
  std::string name;             // output name: ground_cover/<name>_lod0.glb
  std::string path;             // relative to the recipe file
  std::string material = "rock";
  double density = 1.0;
  double scale = 0.3;
  std::array<double, 2> scale_factor{0.75, 1.2};
  double y_offset = -0.1;
  double pitch_variability = 0.1;

  template <class V> void visit(V& v) {
    v.field("name", name, "output name (letters, digits, '-', '_')");
    v.field("path", path, "model file (OBJ, glTF, FBX, PLY), relative to the recipe");
    v.field("material", material, "material slot name of its primitives");
    v.field("density", density, "ρ in n_I = 0.02·ρ·w²/n_models (0 = none)",
            params::at_least(0));
    v.field("scale", scale, "model units to metres", params::greater_than(0));
    v.field("scale_factor", scale_factor, "[min, max) of the random per-instance scale factor");
    v.field("y_offset", y_offset, "metres added to the terrain height");
    v.field("pitch_variability", pitch_variability,
            "tilt = U·π·this about a random horizontal axis", params::between(0, 1));
  }
};

struct GroundCoverParams {
  BillboardParams grass;
  BillboardParams fern1{4, 1.2, 1.2, 0.2, 0.7, {0.75, 1.2}, 0.0, 0.1};
  BillboardParams fern2{4, 1.2, 1.2, 0.2, 0.7, {0.75, 1.2}, 0.0, 0.1};
  FallenLeafParams fallen_leaves;
  TwigParams twigs;
  std::vector<ExternalModelParams> models;  // the reference's Rock1.obj is not shipped
  double trunk_exclusion = 0.0;             // m around each plant of --plants (0 = off)
  double max_instances = 20e6;              // limit on all ground-cover instances
  bool store_instances = true;              // write terrain/instances/<leaf>.inst

  template <class V> void visit(V& v) {
    v.section("grass", grass, "crossed-billboard grass");
    v.section("fern1", fern1, "crossed-billboard fern 1");
    v.section("fern2", fern2, "crossed-billboard fern 2");
    v.section("fallen_leaves", fallen_leaves, "leaf quads lying on the ground");
    v.section("twigs", twigs, "meshed twig grammars lying flat (--twig-model files)");
    v.list("models", models, "external models imported with Assimp (rocks, logs)");
    v.field("trunk_exclusion", trunk_exclusion,
            "no ground cover within this distance (m) of a plant of --plants (plus its "
            "trunk_radius column if present); 0 = off",
            params::at_least(0));
    v.field("max_instances", max_instances,
            "limit on all ground-cover instances together (exit code 4 beyond it); the ids "
            "2^30 + n allow at most 2^30 - 1 instances, whatever this says",
            params::between(0, 3e9));
    v.field("store_instances", store_instances,
            "write every leaf tile's instances to terrain/instances/<leaf>.inst; false = store "
            "none: readers (sylva-quadtree) regenerate each tile's cover on demand from the "
            "recipe and seed, bit for bit the same (FORMATS.md 'Instance list'); needs "
            "trunk_exclusion 0 or no --plants");
  }
};

struct TerrainParams {
  double width = 100.0;   // w: side of the square terrain (m)
  int depth = 4;          // D: quadtree depth, 4^D leaf tiles
  int texture_scale = 2;  // s: ground texture repeats 2^s times per leaf tile side
  TerrainNoiseParams noise;
  TerrainTileParams tiles;
  GroundCoverParams ground_cover;

  template <class V> void visit(V& v) {
    v.field("width", width, "w: side of the square terrain, centred at the origin (m)",
            params::between(0, 1e6, /*lo_open=*/true));
    v.field("depth", depth, "D: quadtree depth (4^D leaf tiles); at most 10",
            params::between(0, kMaxTerrainDepth));
    v.field("texture_scale", texture_scale,
            "s: the ground texture repeats 2^s times per leaf tile side (uv = 2^(D+s)·(x+w/2)/w)",
            params::between(0, kMaxTextureScale));
    v.section("noise", noise, "fractal simplex noise of the heightmap");
    v.section("tiles", tiles, "quadtree tile meshes");
    v.section("ground_cover", ground_cover, "grass, ferns, fallen leaves, twigs, models");
  }
};

}  // namespace sylva
