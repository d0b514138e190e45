# Included by recipes without ground cover: every ground-cover density 0.
terrain:
  ground_cover:
    grass: {density: 0.0}
    fern1: {density: 0.0}
    fern2: {density: 0.0}
    fallen_leaves: {density: 0.0}
    twigs: {density: 0.0}
