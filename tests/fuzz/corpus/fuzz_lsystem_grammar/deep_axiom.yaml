axiom: "F((ÿ1)ÿ)"
rules:
  - "F(x) -> F(x + 1)"
