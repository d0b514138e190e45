# sylva-terrain: heightmap, quadtree terrain tiles, ground cover.
find_package(assimp CONFIG REQUIRED)   # Debian libassimp-dev: assimp::assimp

add_library(sylva_terrain STATIC
  tiles.cpp
  ground_cover.cpp
  model_import.cpp
  terrain_stage.cpp
  tile_parts.cpp
  tile_part_record.cpp
)
add_library(sylva::terrain ALIAS sylva_terrain)
target_link_libraries(sylva_terrain
  PUBLIC sylva::core sylva::formats sylva::recipe sylva::terrain_query sylva::ground_cover TBB::tbb
  PRIVATE sylva::dataset assimp::assimp sylva::warnings)
# Tile heights come from the noise kernel; keep a*b+c unfused here too.
target_compile_options(sylva_terrain PRIVATE -ffp-contract=off)

add_executable(sylva-terrain main.cpp)
target_link_libraries(sylva-terrain PRIVATE sylva::terrain CLI11::CLI11 sylva::warnings)
