axiom: "[Aÿ]ÿ"
rules:
  - "A < A -> B"
  - "A > [A] -> C"
