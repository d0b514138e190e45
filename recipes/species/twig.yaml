# Twig ground cover (seed paper supplement / ForestGenerator Twigs; forestgenerator.md §3.8):
# a small stochastic stick with side shoots, laid flat on the ground (ground_rotation 90).
# Turtle conventions: stages/mesh/TURTLE.md (`!(r)` is a RADIUS: the reference's widths are
# diameters, so the axiom's !(2) and A(10, 1) become !(1) and A(10, 0.5)).

density: 1.0
max_age: 200
seed_radius_multiplier: 2.0
min_iterations: 5
max_iterations: 6
scale: 0.05
min_scale_factor: 0.75
max_scale_factor: 1.25
variants: 2

edges: 5
low_lod_edges: 2
low_lod_leaf_merges: 1
far_lod_vertex_ratio: 0.1
bark_texture_length: 0.5
bark_texture_repeats: 1
ground_rotation: 90
sub_models:
  - name: leaf              # unused by the twig grammar (no ~ and no leafy F)
    material: leaf
    length: 0.05
    width: 0.05

grammar:
  ignore: "AB"
  constants:
    r1: 0.9        # length ratio
    r2: 0.6        # side-shoot length ratio
    a0: 22.5       # branching angle
    d: 137.5       # divergence
    wr: 0.707      # width ratio
  axiom: "!(1) A(10, 0.5)"
  rules:
    - "A(l, w) -> (0.4) !(w) F(l) [ &(a0) B(r2*l, wr*w) ] /(d) A(r1*l, wr*w)"
    - "A(l, w) -> (0.6) !(w) F(l) A(r1*l, wr*w)"
    - "B(l, w) -> (0.3) !(w) F(l) [ +(-a0) $ A(r1*l, wr*w) ]"
    - "B(l, w) -> (0.7) !(w) F(l)"
