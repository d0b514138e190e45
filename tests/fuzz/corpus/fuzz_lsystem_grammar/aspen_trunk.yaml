# Monopodial (Aspen) trunk of forestgenerator.md §3.5 with the Aspen values of §2.4, written
# as grammar data: the product over the nB side-branch slots is an @repeat, and the
# quantities drawn once per model per slot (lS_i, lSm_i, wS_i, aS_i, tH_i, l1_i) are
# per-slot constants indexed by the loop variable. Side branches B stay unexpanded here.
constants:
  m: 6                                            # minIterations: trunk width reaches 0
  e: {range: [0, 0.001], per: model}              # tropism elasticity
  lB: {range: [4, 9], per: model}                 # bare trunk length
  l2: 0                                           # trunk length after the branch block
  lr2: 1                                          # per-iteration decay of l2
  wB: {range: [0.5, 0.7], per: model}             # trunk base diameter
  nT: 10                                          # taper steps
  tP: {range: [7, 8], per: model}                 # taper power
  tF: {range: [0.5, 0.6], per: model}             # taper flare
  nB: {range: [7, 9], integer: true, per: model}  # side branches per iteration (7 or 8)
  lS: {range: [0.5, 0.8], per: slot}
  lSm: {range: [0.2, 0.4], per: slot}
  wS: {range: [0.35, 0.55], per: slot}
  aS: {range: [65, 95], per: slot}                # divergence around the trunk
  tH: {range: [0.7, 0.85], per: slot}
  l1: {range: [0.1, 0.2], per: slot}
  aS5: 0
  vr: 0.04
  lr: 0.5
  aMin: 30
  aMax: 115
functions:
  # height fraction (1 = bottom): exactly 1 at the first expansion
  "h(w, i)": "w == wB ? 1 : w / wB + (i / nB) / m"
  # branch-size profile around tH (1 in the degenerate case h = 0 = tH)
  "g(h, t)": "h <= t ? (t == 0 ? 1 : h / t) : (1 - h) / (1 - t)"
  "b(w, i)": "lSm[i] + (1 - lSm[i]) * g(h(w, i), tH[i])"
  "alpha(w, i)": "aMin + (aMax - aMin) * h(w, i)"
axiom: "T(0,-1,0,e) !(wB*(1+tF)) @repeat(k, nT) !(wB*(1 + ((nT-(k+1))/nT)^tP*tF)) F(lB/nT) @end A(wB, l2)"
rules:
  - "A(w,l) -> @repeat(i, nB) /(aS[i]) [ &(alpha(w, i)) !(w*vr*b(w, i)) F(w*lr) /(aS5) B(w*wS[i]*b(w, i), lS[i]*b(w, i)) ] !(w - i*wB/(m*nB)) F(l1[i]) @end F(l) A(max(w - wB/m, 0), l*lr2)"
