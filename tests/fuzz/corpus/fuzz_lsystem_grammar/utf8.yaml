axiom: A
ignore: "é+"
rules:
  - "A -> Fé"
