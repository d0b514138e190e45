# Twig grammar of the ground cover (forestgenerator.md §3.8; the seed paper's supplementary
# L-system), written as grammar data. Derivation steps ~ U{5, 6}.
constants:
  r1: 0.9      # length ratio along an axis
  r2: 0.6      # length ratio of a side twig
  a0: 22.5     # branching angle (degrees)
  d: 137.5     # divergence angle (degrees)
  wr: 0.707    # width ratio
axiom: "!(2)A(10,1)"
rules:
  - "A(l,w) -> (0.4) !(w)F(l)[&(a0)B(r2*l, wr*w)]/(d)A(r1*l, wr*w)"
  - "A(l,w) -> (0.6) !(w)F(l)A(r1*l, wr*w)"
  - "B(l,w) -> (0.3) !(w)F(l)[+(-a0)$A(r1*l, wr*w)]"
  - "B(l,w) -> (0.7) !(w)F(l)"
