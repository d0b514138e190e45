# A small scene for the tests: seconds, not minutes. 20 m square, depth 2, two species with
# few iterations and two variants, a short simulation and sparse ground cover.
sylva_recipe: 1
name: ci
seed: 5
terrain:
  width: 20
  depth: 2
  tiles:
    leaf_vertices: 9
  ground_cover:
    grass: {density: 0.5}
    fern1: {density: 0.2}
    fern2: {density: 0.0}
    fallen_leaves: {density: 0.2}
    twigs: {density: 0.0}
ecosystem:
  steps: 40
  year_length: 10
  map_size: 128
# A tiny shot: 4 frames at 160x90, low quality (sub-second frames on llvmpipe).
render:
  width: 160
  height: 90
  quality: low
  shadow_map_size: 512
  sky_resolution: 64
  frames: "1-4"
  shot: ci
# Small textures: the material set in well under a second.
materials:
  bark_size: 64
  leaf_width: 32
  leaf_height: 64
  card_size: 64
  ground_size: 64
  twig_size: 32
species:
  - use: species/tree.yaml
    min_iterations: 2
    max_iterations: 3
    variants: 2
    density: 2.0
  - use: species/tree.yaml
    min_iterations: 3
    max_iterations: 4
    variants: 2
    density: 2.0
