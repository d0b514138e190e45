# Pine (seed paper / ForestGenerator PineTree; forestgenerator.md §2.4, §3.5, §3.7).
# Monopodial trunk with whorls of nB = 6 branches (l1 ~ 0: all slots of an iteration at one
# height, l2 between whorls); pine-style side branches that extend every iteration and fork
# left/right while long; needles along every branch segment. Turtle conventions:
# stages/mesh/TURTLE.md (`!(r)` is a RADIUS: the reference's diameters wB are halved).
# Degeneration fix as in aspen.yaml (geometric trunk taper wT, radius-fraction height).

density: 0.5
max_age: 200
seed_radius_multiplier: 2.0
min_iterations: 6
max_iterations: 16
scale: 1.9
min_scale_factor: 0.7
max_scale_factor: 1.1
variants: 3

edges: 8
low_lod_edges: 2
low_lod_leaf_merges: 1
far_lod_vertex_ratio: 0.08
bark_texture_length: 1.0
bark_texture_repeats: 2
sub_models:
  - name: needles           # a tuft of needles (Leaf3 texture in the reference)
    material: needle
    length: 0.4
    width: 0.035
    outline: [0, -0.5,  1, -0.5,  1, 0.5,  0, 0.5]

grammar:
  ignore: "AB"
  constants:
    wT: 0.85                                        # trunk radius ratio per iteration
    e: 0
    lB: {range: [0.6, 2.8], per: model}
    l2: {range: [0.4, 0.6], per: model}             # trunk length between whorls
    lr2: {range: [0.92, 0.98], per: model}          # its decay per iteration
    wB: {range: [0.075, 0.25], per: model}          # RADIUS (reference diameter 0.15-0.5)
    nT: 5
    tP: {range: [5, 6], per: model}
    tF: {range: [0.4, 0.45], per: model}
    nB: 6
    lS: {range: [0.4, 0.8], per: slot}
    lSm: {range: [0.02, 0.03], per: slot}
    wS: {range: [0.2, 0.4], per: slot}
    aS: {range: [50, 70], per: slot}
    tH: 1
    l1: {range: [0, 0.01], per: slot}
    aS5: 0
    vr: 0.25
    lr: 1.0                                         # in trunk RADII (reference 0.5 diameters)
    aMin: 0
    aMax: 115
    aS2: [-5, 5]                                    # per use: roll of each branch segment
    aS3: [-55, -35]                                 # left fork yaw
    aS4: [35, 55]                                   # right fork yaw
    wS2: [0.7, 0.9]
    aU: [1.5, 3.5]
    dL: [1.1, 1.3]
  functions:
    "tw(w, i)": "w - i * (w - w * wT) / nB"
    "h(w, i)": "tw(w, i) / wB"
    "b(w, i)": "lSm[i] + (1 - lSm[i]) * h(w, i) / tH"
    "alpha(w, i)": "aMin + (aMax - aMin) * h(w, i)"
  axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A(wB, l2)"
  rules:
    - "A(w,l) -> @repeat(i, nB) /(aS[i]) [ &(alpha(w, i)) !(w*vr*b(w, i)) F(2*w*lr) /(aS5) B(w*wS[i]*b(w, i), lS[i]*b(w, i)) ] !(tw(w, i)) F(l1[i]) @end F(l) A(w*wT, l*lr2)"
    - "B(w,l) : l >= 0.6 -> /(aS2) !(w) &(-aU) F(l, floor(300*dL*l), 0, 140, 40) [ +(aS3) B(w*wS2, 0.7*l) ] [ +(aS4) B(w*wS2, 0.7*l) ] B(w*wS2, 0.7*l)"
    - "B(w,l) : l >= 0.3 && l < 0.6 -> (0.6) /(aS2) !(w) &(-aU) F(l, floor(300*dL*l), 0, 140, 40) [ +(aS3) B(w*wS2, 0.7*l) ] [ +(aS4) B(w*wS2, 0.7*l) ] B(w*wS2, 0.7*l)"
    - "B(w,l) : l >= 0.3 && l < 0.6 -> (0.4) /(aS2) !(w) &(-aU) F(l, floor(300*dL*l), 0, 140, 40) B(w*wS2, 0.7*l)"
    - "B(w,l) : l < 0.3 -> /(aS2) !(w) &(-aU) F(l, floor(300*dL*l), 0, 140, 40) B(w*wS2, 0.7*l)"
  final_rules:
    - "A(w,l) -> !(w) F(8*w) %"
