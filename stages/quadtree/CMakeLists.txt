add_library(sylva_quadtree STATIC quadtree_stage.cpp streamed.cpp part_record.cpp)
add_library(sylva::quadtree ALIAS sylva_quadtree)
target_link_libraries(sylva_quadtree
  PUBLIC sylva::scene sylva::formats sylva::recipe sylva::terrain_query sylva::ground_cover
  PRIVATE sylva::dataset sylva::warnings)

add_executable(sylva-quadtree main.cpp)
target_link_libraries(sylva-quadtree PRIVATE sylva::quadtree CLI11::CLI11 sylva::warnings)
