# The seed's singleTree.yaml (forestgenerator.md §2.6): one aspen on a 7.072 m square
# (w²·0.02 ≈ 1 plant), depth 0, no culling, no ground cover, 1000×1000 frames.
sylva_recipe: 1
include: no-ground-cover.yaml
name: single-tree
seed: 2
terrain:
  width: 7.072
  depth: 0
ecosystem:
  steps: 0
quadtree:
  frustum_culling: false
render:
  width: 1000
  height: 1000
species:
  - use: species/aspen.yaml
    density: 1.0
    max_age: 100
