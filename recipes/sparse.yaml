# The seed's sparse.yaml (forestgenerator.md §2.6): 300 simulation steps, five species at
# low densities, the poplar seeding farther (seed radius ×3).
sylva_recipe: 1
include: default.yaml
name: sparse
seed: 3177153814841920125
ecosystem:
  steps: 300
species:
  - use: species/branching.yaml
    density: 0.1
  - use: species/oak.yaml
    density: 0.07
  - use: species/aspen.yaml
    density: 0.2
  - use: species/poplar.yaml
    density: 0.3
    seed_radius_multiplier: 3.0
  - use: species/pine.yaml
    density: 0.2
