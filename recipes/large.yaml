# The seed's large.yaml (forestgenerator.md §2.6): a 400 m square, depth 5, τ 1.1, five
# species with one model per growth stage, coarser tiles, no twigs, rocks or leaves.
sylva_recipe: 1
include: default.yaml
name: large
seed: 12
terrain:
  width: 400
  depth: 5
  texture_scale: 3
  tiles:
    leaf_vertices: 33
  ground_cover:
    fallen_leaves: {density: 0.0}
    twigs: {density: 0.0}
quadtree:
  threshold: 1.1
species:
  - use: species/branching.yaml
    density: 0.65
    variants: 1
  - use: species/oak.yaml
    density: 0.75
    variants: 1
  - use: species/aspen.yaml
    density: 0.6
    variants: 1
  - use: species/poplar.yaml
    density: 0.4
    variants: 1
  - use: species/pine.yaml
    density: 0.3
    variants: 1
