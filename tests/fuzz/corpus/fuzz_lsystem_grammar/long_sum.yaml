axiom: "F(1+1ÿ)"
rules:
  - "F(x) -> F(x * 1.0001€)"
