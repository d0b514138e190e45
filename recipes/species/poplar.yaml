# Poplar (seed paper / ForestGenerator PoplarTree; forestgenerator.md §2.4, §3.5, §3.6).
# Monopodial trunk, two steep side branches per iteration (not height-varying), alternating
# twigs: narrow and tall. Turtle conventions: stages/mesh/TURTLE.md (`!(r)` is a RADIUS, so
# the reference's diameters wB are halved here). The degeneration fix is as in aspen.yaml:
# geometric trunk taper wT, monotone in-iteration taper, height fraction = radius fraction.

density: 0.5
max_age: 200
seed_radius_multiplier: 2.75
min_iterations: 6
max_iterations: 18
scale: 0.7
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
  - name: leaf              # Leaf2 (hazel): broad with a pointed tip
    material: leaf
    length: 0.15
    width: 0.15
    outline: [0, 0,  0.35, -0.45,  0.75, -0.35,  1, 0,  0.75, 0.35,  0.35, 0.45]

grammar:
  ignore: "AB"
  constants:
    wT: 0.8                                         # trunk radius ratio per iteration
    e: -0.01                                        # negative: bends away from gravity (upward)
    lB: {range: [0, 0.5], per: model}
    l2: 0
    lr2: 1
    wB: {range: [0.3, 0.45], per: model}            # RADIUS (reference diameter 0.6-0.9)
    nT: 3
    tP: {range: [3, 3.5], per: model}
    tF: {range: [0.25, 0.3], per: model}
    nB: 2
    nB2: {range: [20, 30], integer: true, per: model}  # 20..29
    lS: {range: [1.1, 1.2], per: slot}
    lSm: {range: [1, 1.2], per: slot}
    wS: {range: [0.2, 0.4], per: slot}
    aB: {range: [20, 35], per: slot}                # branch pitch (heightVaryingAngles: false)
    aS: {range: [70, 90], per: slot}
    tH: 1
    l1: {range: [0.45, 0.55], per: slot}
    aS5: 0
    vr: 0.2
    lr: 0
    wS2: {range: [0.1, 0.3], per: slot}
    aS2: {range: [120, 160], per: slot}
    aS3: {range: [20, 40], per: slot}
    aS4: {range: [-30, -10], per: slot}
    lS2: {range: [0.25, 0.4], per: slot}
    lS3: {range: [0.2, 0.35], per: slot}
    lS4: {range: [0.2, 0.35], per: slot}
    aU: {range: [0.6, 1.8], per: slot}
    dL: [0.9, 1.1]
  functions:
    "tw(w, i)": "w - i * (w - w * wT) / nB"
    "h(w, i)": "tw(w, i) / wB"
    "g(h, t)": "h <= t ? (t == 0 ? 1 : h / t) : (1 - h) / (1 - t)"
    "b(w, i)": "lSm[i] + (1 - lSm[i]) * g(h(w, i), tH)"
    "leaves(j, l)": "floor((sqrt(nB2 - j) + 2) * 4 * dL * l)"
  axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A(wB, l2)"
  rules:
    - "A(w,l) -> @repeat(i, nB) /(aS[i]) [ &(aB[i]) !(w*vr*b(w, i)) F(2*w*lr) /(aS5) B(w*wS[i]*b(w, i), lS[i]*b(w, i)) ] !(tw(w, i)) F(l1[i]) @end F(l) A(w*wT, l*lr2)"
    - "B(w,l) -> @repeat(j, nB2) !(w*(1 - j/nB2)) F(l*lS2[j]) [ /(j*aS2[j]) &(aS3[j]) !(wS2[j]*w*(1 - j/nB2)) F(sqrt(nB2 - j)*l*lS3[j], leaves(j, l), 0, 140, 40) &(aS4[j]) F(sqrt(nB2 - j)*l*lS4[j], leaves(j, l), 0, 140, 40) % ] &(-aU[j]) @end F(l/2) %"
  final_rules:
    - "A(w,l) -> !(w) F(6*w) %"
