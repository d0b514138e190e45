# Aspen (seed paper / ForestGenerator AspenTree; forestgenerator.md §2.4, §3.5, §3.6).
# Monopodial trunk with alternating side branches. Turtle conventions: stages/mesh/TURTLE.md
# (`!(r)` is a RADIUS, so the reference's diameters wB are halved here).
#
# Sylva fixes the reference's degeneration (§10.1): the trunk radius falls geometrically by
# wT per iteration (never 0), the taper inside an iteration is monotone, and the height
# fraction h is the actual radius fraction, so every growth stage up to max_iterations is
# a taller, valid tree. The top bud closes into a cone (final rule).

# ---- ecology, growth (sylva-ecosystem, sylva-mesh)
density: 0.5
max_age: 200
seed_radius_multiplier: 2.0
min_iterations: 6
max_iterations: 11
scale: 0.9
min_scale_factor: 0.7
max_scale_factor: 1.1
variants: 3

# ---- geometry (sylva-mesh)
edges: 6
low_lod_edges: 2
low_lod_leaf_merges: 1
far_lod_vertex_ratio: 0.08
bark_texture_length: 1.0
bark_texture_repeats: 2
sub_models:
  - name: leaf              # Autumn_leaf_08: a rounded, pointed leaf
    material: leaf
    length: 0.28
    width: 0.28
    outline: [0, 0,  0.3, -0.42,  0.72, -0.42,  1, 0,  0.72, 0.42,  0.3, 0.42]

grammar:
  ignore: "AB"
  constants:
    wT: 0.681                                       # trunk radius ratio per iteration (0.1^(1/6))
    e: {range: [0, 0.001], per: model}              # tropism elasticity
    lB: {range: [4, 9], per: model}                 # bare trunk length
    l2: 0                                           # trunk length after the branch block
    lr2: 1                                          # per-iteration decay of l2
    wB: {range: [0.25, 0.35], per: model}           # trunk base RADIUS (reference diameter 0.5-0.7)
    nT: 10                                          # taper steps
    tP: {range: [7, 8], per: model}                 # taper power
    tF: {range: [0.5, 0.6], per: model}             # taper flare
    nB: {range: [7, 9], integer: true, per: model}  # side branches per iteration (7 or 8)
    nB2: {range: [15, 19], integer: true, per: model}  # twigs per side branch (15..18)
    lS: {range: [0.5, 0.8], per: slot}
    lSm: {range: [0.2, 0.4], per: slot}
    wS: {range: [0.35, 0.55], per: slot}
    aS: {range: [65, 95], per: slot}                # divergence around the trunk
    tH: {range: [0.7, 0.85], per: slot}
    l1: {range: [0.1, 0.2], per: slot}
    aS5: 0
    vr: 0.04
    lr: 1.0                                         # branch base offset in trunk RADII (reference 0.5 diameters)
    aMin: 30
    aMax: 115
    wS2: {range: [0.35, 0.45], per: slot}
    aS2: {range: [120, 160], per: slot}
    aS3: {range: [40, 80], per: slot}
    aS4: {range: [35, 55], per: slot}
    lS2: {range: [0.33, 0.5], per: slot}
    lS3: {range: [0.33, 0.5], per: slot}
    lS4: {range: [0.3, 0.4], per: slot}
    aU: {range: [0.5, 2.5], per: slot}
    dL: [0.8, 0.9]                                  # leaf density, drawn per use
  functions:
    # trunk radius at slot i of the iteration whose bud radius is w (monotone taper)
    "tw(w, i)": "w - i * (w - w * wT) / nB"
    # height fraction (1 = bottom, -> 0 at the top): the radius fraction
    "h(w, i)": "tw(w, i) / wB"
    "g(h, t)": "h <= t ? (t == 0 ? 1 : h / t) : (1 - h) / (1 - t)"
    "b(w, i)": "lSm[i] + (1 - lSm[i]) * g(h(w, i), tH[i])"
    "alpha(w, i)": "aMin + (aMax - aMin) * h(w, i)"
    "leaves(j, l)": "floor((sqrt(nB2 - j) + 2) * 4 * dL * l)"
  axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A(wB, l2)"
  rules:
    - "A(w,l) -> @repeat(i, nB) /(aS[i]) [ &(alpha(w, i)) !(w*vr*b(w, i)) F(2*w*lr) /(aS5) B(w*wS[i]*b(w, i), lS[i]*b(w, i)) ] !(tw(w, i)) F(l1[i]) @end F(l) A(w*wT, l*lr2)"
    - "B(w,l) -> @repeat(j, nB2) !(w*(1 - j/nB2)) F(l*lS2[j]) [ /(j*aS2[j]) &(aS3[j]) !(wS2[j]*w*(1 - j/nB2)) F(sqrt(nB2 - j)*l*lS3[j], leaves(j, l), 0, 140, 40) &(aS4[j]) F(sqrt(nB2 - j)*l*lS4[j], leaves(j, l), 0, 140, 40) % ] &(-aU[j]) @end F(l/2) %"
  final_rules:
    - "A(w,l) -> !(w) F(6*w) %"
