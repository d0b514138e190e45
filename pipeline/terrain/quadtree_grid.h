#pragma once
// The complete quadtree of depth D over the terrain square: node naming, linear node
// index ↔ (level, i, j), node bounds, and the leaf that contains a point. Shared by
// sylva-terrain (tiles, ground-cover bins) and sylva-quadtree (the scene).
//
// Frame: metres, y up; the square [-w/2, w/2]² in (x, z), centred at the origin. Level d
// has 2^d × 2^d nodes of width w / 2^d; node (d, i, j) spans
//   x ∈ [-w/2 + i·w/2^d, -w/2 + (i+1)·w/2^d],  z ∈ [-w/2 + j·w/2^d, …]
// (i along +x, j along +z). Linear index: all nodes of level 0, then level 1, … and inside
// a level row-major by j then i: index = (4^d − 1)/3 + j·2^d + i. Children of (d, i, j) are
// (d+1, 2i + a, 2j + b), a, b ∈ {0, 1}.
// Thread-safety: immutable value type.

#include <cstdint>
#include <string>

namespace sylva::terrain {

struct TileKey {
  int level = 0;
  int i = 0;  // along +x
  int j = 0;  // along +z
  bool operator==(const TileKey&) const = default;
  // "L<d>_<i>_<j>" (file stem of tile meshes and instance lists).
  std::string name() const;
};

struct Bounds2 {
  double x0 = 0, z0 = 0, x1 = 0, z1 = 0;  // min and max corners
  double width() const { return x1 - x0; }
  double centre_x() const { return 0.5 * (x0 + x1); }
  double centre_z() const { return 0.5 * (z0 + z1); }
};

class QuadtreeGrid {
 public:
  QuadtreeGrid(double width, int depth);

  double width() const { return width_; }
  int depth() const { return depth_; }
  // Nodes per side at a level: 2^level.
  int64_t side(int level) const { return int64_t{1} << level; }
  // Width of a node of `level`.
  double node_width(int level) const;
  int64_t node_count() const;              // all levels
  int64_t level_count(int level) const;    // 4^level
  int64_t leaf_count() const { return level_count(depth_); }

  int64_t index(const TileKey& k) const;
  TileKey key(int64_t index) const;
  // Bounds of a node; edges are computed as -w/2 + i·(w/2^d) so that neighbours share them
  // bitwise.
  Bounds2 bounds(const TileKey& k) const;
  // The leaf containing (x, z); points on the far edge belong to the last leaf; points
  // outside are clamped to the nearest leaf.
  TileKey leaf_at(double x, double z) const;
  TileKey parent(const TileKey& k) const { return {k.level - 1, k.i / 2, k.j / 2}; }

 private:
  double width_;
  int depth_;
};

}  // namespace sylva::terrain
