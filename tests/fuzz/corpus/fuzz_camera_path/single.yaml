keyframes: [{time: 0, position: [0.5, 2, 0.25], look_at: [1, 2, 3]}]
