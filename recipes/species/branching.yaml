# Branching tree ("tree 1" of the seed paper / ForestGenerator BranchingTree;
# forestgenerator.md §2.4, §3.3, §3.4): sympodial forks, every segment lengthens (rl) and
# thickens (rw) each iteration, one leaf cluster per branch tip. Turtle conventions:
# stages/mesh/TURTLE.md (`!(r)` is a RADIUS: the reference's diameters are halved, the new
# segment radius !(rw) becomes !(0.5*rw); growth multiplies both alike).

density: 0.5
max_age: 200
seed_radius_multiplier: 2.0
min_iterations: 5
max_iterations: 9
scale: 0.01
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
  - name: leaf              # Leaf1 (sycamore-like) cluster card
    material: leaf
    length: 0.7
    width: 0.7
    outline: [0, -0.5,  1, -0.5,  1, 0.5,  0, 0.5]

grammar:
  ignore: "A"
  constants:
    e: {range: [0.05, 0.057], per: model}           # tropism elasticity (gravity)
    lB: {range: [150, 250], per: model}             # trunk base length
    wB: {range: [0.5, 0.55], per: model}            # trunk base RADIUS (reference diameter 1-1.1)
    nT: 7
    tP: {range: [6, 7], per: model}
    tF: {range: [0.5, 0.7], per: model}
    a0: [15, 30]                                    # pitch of the continuing child
    a1: [15, 30]                                    # pitch of the other children
    a2: [-15, 15]                                   # roll at each split
    l1: [45, 55]
    bO: [0, 20]                                     # offset between split children
    t10: [120, 240]                                 # option 1 (p 0.3): one more child
    t20: [60, 110]                                  # option 2 (p 0.7): two more children
    t21: [120, 150]
    rl: [1, 1.3]
    rw: [1.8, 1.82]
  axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A"
  rules:
    - "A -> (0.3) !(0.5*rw) /(a2) F(l1) [ &(a0) F(l1) A ] F(bO) /(t10) [ &(a1) F(l1) A ]"
    - "A -> (0.7) !(0.5*rw) /(a2) F(l1) [ &(a0) F(l1) A ] F(bO) /(t20) [ &(a1) F(l1) A ] F(bO) /(t21) [ &(a1) F(l1) A ]"
    - "F(l) -> F(l*rl)"
    - "!(w) -> !(w*rw)"
  final_rules:
    - "A -> ~(0)"
