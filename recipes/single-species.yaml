# The seed's singleTypeForest.yaml (forestgenerator.md §2.6): aspens only at density 1,
# depth 2, no ground cover, initial placement only.
sylva_recipe: 1
include: no-ground-cover.yaml
name: single-species
seed: 6576987772417248553
terrain:
  width: 100
  depth: 2
ecosystem:
  steps: 0
species:
  - use: species/aspen.yaml
    density: 1.0
