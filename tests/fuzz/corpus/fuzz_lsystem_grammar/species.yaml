name: t
grammar:
  axiom: "A(1)"
  constants:
    n: {range: [2, 4], integer: true, per: model}
    a: [10, 20]
  functions:
    "h(x)": "x > 1 ? x / 2 : x * 2"
  rules:
    - "A(x) -> (0.5) @repeat(i, n) [+(a*i)F(h(x))] @end A(x*0.9)"
    - "A(x) -> (0.5) F(x)A(uniform(0.5, 1.5))"
