#pragma once
// Terrain tiles for every node of the quadtree, after the seed paper's supplement
// (Newlands & Zauner): a regular grid per tile, normals and tangents by central differences
// over a one-sample border, texture coordinates uv = 2^(D+s)·(x + w/2)/w.
//
// Seams and levels. Every level samples one global grid: the leaf grid of N = 2^D·(n_D − 1)
// steps across the terrain (the heightmap). A level-d tile with n_d vertices per side uses
// every stride_d-th grid line, stride_d = 2^(D−d)·(n_D − 1)/(n_d − 1). Every vertex attribute
// is a function of the global grid indices and the level only, so tiles of one level share
// their border vertices bit for bit. Tiles of different levels meet without cracks through
// skirts: each tile edge carries a vertical strip hanging `skirt_depth` below it, with
// skirt_depth = 2·max |coarse edge − leaf samples| + margin over all edges of all levels.
// Any two levels' edge polylines interpolate leaf samples, so they are never further apart
// than that, and the higher edge's skirt closes the gap.

#include <cstdint>
#include <vector>

#include "pipeline/formats/mesh_glb.h"
#include "pipeline/terrain/heightfield.h"
#include "pipeline/terrain/noise.h"
#include "pipeline/terrain/quadtree_grid.h"

namespace sylva::terrain {

struct TerrainLayout {
  double width = 100;
  int depth = 4;
  int texture_scale = 2;
  std::vector<int> vertices;  // per level 0..depth, vertices per tile side
  double skirt_margin = 0.05;

  int64_t leaf_steps() const;       // N: grid steps across the terrain
  int64_t tile_steps(int level) const;  // grid steps across one tile of `level`
  int64_t stride(int level) const;  // grid steps between neighbouring vertices of `level`
  int64_t tile_vertex_count(int level) const;  // grid + skirts
  int64_t total_vertices() const;   // all tiles of all levels
};

// Samples the noise on the leaf grid: (N+1)² heights, rows in parallel.
Heightfield build_heightfield(const TerrainLayout& layout, const FractalNoise& noise);

class TileBuilder {
 public:
  // Computes the skirt depth from `hf` (which must be build_heightfield(layout, noise)).
  TileBuilder(const TerrainLayout& layout, const Heightfield& hf, const FractalNoise& noise);

  double skirt_depth() const { return skirt_depth_; }
  const QuadtreeGrid& grid() const { return grid_; }

  // The mesh of one node: primitive "terrain" with the (n_d)² grid vertices first
  // (index a + b·n_d, a along +x) followed by 4·n_d skirt vertices (south, east, north,
  // west edges); extras hold tile, bounds and skirt depth.
  Mesh build(const TileKey& key) const;

  // Height at global grid indices (gi, gj), also outside the heightmap (the one-sample
  // border of edge tiles), bitwise identical wherever it is evaluated.
  float grid_height(int64_t gi, int64_t gj) const;

 private:
  double compute_skirt_depth() const;
  // grid_height() for a vertex of `level` or one of its central-difference neighbours:
  // the heightmap, or the ring of that level outside it.
  float level_height(int level, int64_t gi, int64_t gj) const;

  const TerrainLayout& layout_;
  const Heightfield& hf_;
  const FractalNoise& noise_;
  QuadtreeGrid grid_;
  double skirt_depth_ = 0;
  // Per level: the noise heights one stride outside the heightmap (gi = −stride, gi = N +
  // stride, gj = −stride, gj = N + stride at every stride-th grid line of the other axis),
  // the only points outside it that build() reads, computed once with the batched noise.
  struct Ring {
    std::vector<float> west, east, south, north;
  };
  std::vector<Ring> rings_;
  // Per level: the triangle list (grid, then skirts), the same for every tile of the level.
  std::vector<std::vector<uint32_t>> indices_;
};

}  // namespace sylva::terrain
