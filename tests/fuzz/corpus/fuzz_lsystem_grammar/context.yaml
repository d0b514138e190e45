axiom: "ABC[DE][SG[HI[JK]L]MNO]"
ignore: "+-"
rules:
  - "B C < S > G [ H ] M -> X"
  - "b < a -> b"
final_rules:
  - "X -> ~(0)"
