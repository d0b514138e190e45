axiom: "@repeat(i, 2) F @end"
rules: []
