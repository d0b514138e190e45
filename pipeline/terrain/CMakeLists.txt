# ---- sylva::terrain_query: the terrain surface every stage may query (noise height
#      function, the heightmap EXR with height/normal queries, quadtree node geometry).
add_library(sylva_terrain_query STATIC
  noise.cpp
  heightfield.cpp
  quadtree_grid.cpp
)
add_library(sylva::terrain_query ALIAS sylva_terrain_query)
target_link_libraries(sylva_terrain_query
  PUBLIC sylva::core
  PRIVATE OpenEXR::OpenEXR sylva::warnings)
# Bitwise-reproducible heights on every machine: never fuse a*b+c into an FMA.
target_compile_options(sylva_terrain_query PRIVATE -ffp-contract=off)

# ---- sylva::ground_cover: a leaf tile's ground cover regenerated on demand from the recipe
#      (the plan, the tile's surface from the noise, placement); sylva-terrain places with it,
#      the scene readers call it per tile instead of storing every instance.
add_library(sylva_ground_cover STATIC ground_cover.cpp)
add_library(sylva::ground_cover ALIAS sylva_ground_cover)
target_link_libraries(sylva_ground_cover
  PUBLIC sylva::core sylva::formats sylva::recipe sylva::terrain_query
  PRIVATE sylva::dataset sylva::warnings)
# The surface must give the heightmap's bits: never fuse a*b+c into an FMA.
target_compile_options(sylva_ground_cover PRIVATE -ffp-contract=off)
