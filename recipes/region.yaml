# A 10 km × 10 km region (100 km²) of the default forest, generated with bounded memory:
# the default recipe's species, a quadtree of depth 8 (leaf tiles of 39 m with 17 × 17
# vertices, 2.4 m apart; 25 M tile vertices in all), and a 4-frame walk of the automatic
# path camera. Measured time, memory and disk: README "Recipes" and BENCHMARKS.md
# "A 100 km² region".
#
# The ground cover is regenerated from the recipe wherever it is needed
# (store_instances: false) and the scene builder writes it page row by page row, so no
# stage holds the region's cover. Its densities are a fifth of the default's for grass and
# fallen leaves (ferns, twigs and rocks unchanged): 369 M instances, which keeps the
# ground-cover ids (2^30 + n) and the scene pages (≈ 16 bytes per instance) within bounds.
#
# The single-file glb export cannot hold a region (2^24 instances): the export is a 3D Tiles
# tileset (about 10 min, 7.6 GB on 2 cores); `sylva run recipes/region.yaml --skip export`
# builds the rest.
sylva_recipe: 1
include: default.yaml
name: region
terrain:
  width: 10000
  depth: 8
  tiles:
    leaf_vertices: 17
  ground_cover:
    max_instances: 1.0e9
    grass: {density: 4}           # 0.2 × the default 20
    fallen_leaves: {density: 0.2} # 0.2 × the default 1
quadtree:
  max_instances: 1.0e9
export:
  format: 3dtiles
render:
  frames: "1-4"
  shot: walk
  camera:
    mode: path
    fps: 30
    margin: 20
    path:
      speed: 1.2
      height: 1.6
      pitch: -3
      clearance: 0.5
      margin: 20
