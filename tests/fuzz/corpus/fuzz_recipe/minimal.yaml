sylva_recipe: 1
name: fuzz
include: base.yaml
