name: oak
grammar:
  axiom: "A(1)"
  functions:
    "f(x)": "x + 1"
    "g(x)": "f(f(x))"
    "h(x)": "g(g(x))"
  rules:
    - "A(x) -> F(h(x))A(x)"
