fps: 24
keyframes:
  - time: 0
    position: [0, 2, -10]
    look_at: [0, 2, 0]
    fov: 45
  - time: 1.5
    position: [5, 3, -5]
    look_at: [0, 1, 0]
