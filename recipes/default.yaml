# The seed paper's default scene (ForestGenerator default.yaml; forestgenerator.md §2.2-2.6):
# a 100 m square, quadtree depth 4, the shipped tree species at density 0.5 and the default
# ground cover (grass, two ferns, fallen leaves, twigs meshed from the twig grammar). The seed's generic "Monopodial" tree has no
# species file here; its five other species are used. Values not given are the defaults of
# each section (see `sylva-<stage> --help`).
sylva_recipe: 1
name: default
seed: 12
terrain:
  width: 100
  depth: 4
ecosystem:
  steps: 400
quadtree:
  threshold: 1.5
# A short shot at the default resolution (1400x780, high quality) from random cameras.
render:
  frames: "1-4"
  shot: main
species:
  - use: species/branching.yaml
  - use: species/oak.yaml
  - use: species/aspen.yaml
  - use: species/poplar.yaml
  - use: species/pine.yaml
twig_species:
  - use: species/twig.yaml
