# The seed's dense.yaml (forestgenerator.md §2.6): no competition (the initial placement
# only), depth 3, three species at high density, the oak grown 11-15 iterations.
sylva_recipe: 1
include: default.yaml
name: dense
seed: 926441221539677877
terrain:
  depth: 3
ecosystem:
  steps: 0
species:
  - use: species/branching.yaml
    density: 2.0
  - use: species/oak.yaml
    density: 3.0
    min_iterations: 11
    max_iterations: 15
  - use: species/pine.yaml
    density: 3.0
