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
