# A walk through the default forest (recipes/default.yaml) for video, optical flow, COLMAP and
# NeRF datasets: the automatic path camera (render.camera.mode path, no keyframe file) walks
# at 1.2 m/s with its eye 1.6 m above the ground, turning at most 45°/s, and keeps 0.5 m
# from every trunk and rock and 20 m from the terrain's edge (so that the views still see
# forest). Frame n's pose depends only on the recipe, the seed and n: chunks of a farm
# render agree with one run. 240 frames at 30 fps: 8 s, about 8 m (it starts at rest).
# For a path through chosen points give a keyframe file: render.camera.file (see README).
sylva_recipe: 1
include: default.yaml
name: path
render:
  frames: "1-240"
  shot: walk
  camera:
    mode: path
    fps: 30
    path:
      speed: 1.2
      height: 1.6
      pitch: -3
      clearance: 0.5
      margin: 20
