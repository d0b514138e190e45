# One square kilometre of the default forest: the default recipe's species, ground cover and
# render settings on a 1000 m terrain, quadtree depth 6 (leaf tiles of 15.6 m; depth 7 would
# pass the 50 M tile-vertex limit), and a short random-camera shot. The grass is at 0.9 of its
# default density so that the single-file export stays under export.max_instances (16 M,
# float32-exact ids) until there is a tiled export. Measured figures: BENCHMARKS.md
# "The 1 km² landscape recipe".
sylva_recipe: 1
include: default.yaml
name: landscape
terrain:
  width: 1000
  depth: 6
  ground_cover:
    grass: {density: 18}     # 0.9 × the default 20
render:
  frames: "1-3"
