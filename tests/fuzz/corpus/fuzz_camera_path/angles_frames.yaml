keyframes:
  - frame: 1
    position: [0, 1.7, 0]
    yaw: 170
    pitch: -5
    roll: 2
  - frame: 10
    position: [1, 1.7, 2]
    yaw: -170
    pitch: 10
    fov: 60
  - frame: 20
    position: [2, 1.5, 4.5]
    yaw: 90
