sylva_recipe: 1
name: fuzz
seed: 5
include: [base.yaml]
terrain:
  width: 30
  ground_cover:
    grass: {density: 0.5}
    fern1: {density: 0.2}
species:
  - use: species/tree.yaml
    min_iterations: 1
    max_iterations: 2
    variants: 2
    density: 2.0
  - use: species/tree.yaml
    name: other
    density: 0.5
