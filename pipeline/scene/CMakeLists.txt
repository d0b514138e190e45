# ---- sylva::scene: the assembled scene (quadtree + pooled meshes + instances), its file
#      format, and LOD selection / frustum culling for sylva-render and sylva-export.
add_library(sylva_scene STATIC
  scene.cpp
  paged.cpp
  lod.cpp
  far_lod.cpp
)
add_library(sylva::scene ALIAS sylva_scene)
target_link_libraries(sylva_scene
  PUBLIC sylva::core sylva::formats sylva::terrain_query
  PRIVATE meshoptimizer::meshoptimizer sylva::warnings)
