add_library(sylva_mesh STATIC
  turtle.cpp
  tree_mesh.cpp
  tree_sizes.cpp
  mesh_stage.cpp
)
add_library(sylva::mesh ALIAS sylva_mesh)
target_link_libraries(sylva_mesh
  PUBLIC sylva::core sylva::formats sylva::recipe
  PRIVATE sylva::dataset sylva::warnings)

add_executable(sylva-mesh main.cpp)
target_link_libraries(sylva-mesh PRIVATE sylva::mesh CLI11::CLI11 sylva::warnings)
