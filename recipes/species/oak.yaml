# Oak (seed paper / ForestGenerator OakTree; forestgenerator.md §2.4, §3.3, §3.4): sympodial,
# with side branches (pS) and broad, rolled splits. Turtle conventions: stages/mesh/TURTLE.md
# (`!(r)` is a RADIUS: the reference's diameters are halved, !(rw) becomes !(0.5*rw)).

density: 0.5
max_age: 200
seed_radius_multiplier: 2.0
min_iterations: 8
max_iterations: 13
scale: 0.015
min_scale_factor: 0.7
max_scale_factor: 1.1
variants: 3

edges: 6
low_lod_edges: 2
low_lod_leaf_merges: 1
far_lod_vertex_ratio: 0.08
bark_texture_length: 1.0
bark_texture_repeats: 2
sub_models:
  - name: leaf              # LeafSet016 (oak) cluster card, lobed outline
    material: leaf
    length: 0.4
    width: 0.4
    outline: [0, 0,  0.2, -0.35,  0.6, -0.5,  1, -0.2,  1, 0.2,  0.6, 0.5,  0.2, 0.35]

grammar:
  ignore: "A"
  constants:
    e: 0.01
    lB: {range: [200, 300], per: model}
    wB: {range: [0.5, 0.55], per: model}            # RADIUS (reference diameter 1-1.1)
    nT: 6
    tP: {range: [6, 7], per: model}
    tF: {range: [0.6, 0.75], per: model}
    pS: 0.48                                        # probability of a side branch
    a0: [0, 10]
    a1: [10, 35]
    a2: [25, 35]
    l1: 30
    l2: [0.4, 0.5]
    l3: 0.6
    bO: [5, 35]
    aS: [20, 40]
    t10: [120, 240]
    rl: [1, 1.1]
    rw: [1.4, 1.42]
  axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A"
  rules:
    - "A -> (0.5*(1-pS)) !(0.5*rw) /(a2) F(l1) [ &(a0) F(l1) A ]"
    - "A -> (0.5*pS) !(0.5*rw) /(a2) F(l2*l1) [ &(aS) A ] F(l3*l1) [ &(a0) F(l1) A ]"
    - "A -> (0.5*(1-pS)) !(0.5*rw) /(a2) F(l1) [ &(a0) F(l1) A ] F(bO) /(t10) [ &(a1) F(l1) A ]"
    - "A -> (0.5*pS) !(0.5*rw) /(a2) F(l2*l1) [ &(aS) A ] F(l3*l1) [ &(a0) F(l1) A ] F(bO) /(t10) [ &(a1) F(l1) A ]"
    - "F(l) -> F(l*rl)"
    - "!(w) -> !(w*rw)"
  final_rules:
    - "A -> ~(0)"
