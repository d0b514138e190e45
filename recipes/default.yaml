# The seed paper's default scene (ForestGenerator default.yaml; forestgenerator.md §2.2-2.6):
# a 100 m square, quadtree depth 4, the shipped tree species at density 0.5 and the default
# ground cover (grass, two ferns, fallen leaves, twigs meshed from the twig grammar). The seed's generic "Monopodial" tree has no
# species file here; its five other species are used. Values not given are the defaults of
# each section (see `sylva-<stage> --help`).
sylva_recipe: 1
name: default
# Every species of the seed paper's default scene stays alive at this seed (1 ha, about 100
# trees: at other seeds one species may lose the competition; stats.json says how many of
# each survive). A test checks it: tests/e2e/driver_contract_test.cpp.
seed: 1
terrain:
  width: 100
  depth: 4
  ground_cover:
    # The scene builder regenerates each tile's cover from the recipe (bit-identical; FORMATS.md
    # "Instance list"): no per-tile instance lists on disk (9 MiB less here, 0.8 GiB at 1 km²).
    store_instances: false
    # The reference's Rock1.obj cannot be redistributed: a CC0 procedural boulder
    # (scripts/make_rock.py) at the reference's external-model settings.
    models:
      - {name: rock, path: models/rock.obj, density: 1.0, scale: 0.3}
ecosystem:
  steps: 400
quadtree:
  threshold: 1.5
# A short shot at the default resolution (1400x780, high quality) from random cameras at
# walking eye level (the reference's random data collection used 0.15-0.85 m, inside the
# grass; `--set render.camera.height_min=0.15` gives that ground-robot view back).
render:
  frames: "1-4"
  shot: main
  camera:
    height_min: 1.4
    height_max: 1.9
    pitch_min: -8
    pitch_max: 12
    margin: 20           # m from the terrain edge: views across it still see forest
# Procedural textures (sylva-materials): the defaults, 512-texel maps (leaves 256x512),
# styles and colours chosen by species name. To change them, e.g.:
# materials:
#   bark_size: 1024
#   species:
#     - {name: oak, bark: plated, leaf_colour: [0.05, 0.12, 0.03]}
#   files:                     # your own maps instead of generated ones (relative to here)
#     - {name: rock, albedo: textures/rock_albedo.png}
species:
  - use: species/branching.yaml
  - use: species/oak.yaml
  - use: species/aspen.yaml
  - use: species/poplar.yaml
  - use: species/pine.yaml
twig_species:
  - use: species/twig.yaml
