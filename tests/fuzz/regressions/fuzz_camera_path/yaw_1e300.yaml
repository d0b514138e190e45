keyframes:
  - {time: 0, position: [0, 2, 0], yaw: 0}
  - {time: 1, position: [0, 2, 1], yaw: 1e300}
