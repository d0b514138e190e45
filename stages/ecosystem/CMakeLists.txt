# sylva-ecosystem: tree distribution by the seed paper's competition simulation.
add_library(sylva_ecosystem STATIC
  plant_model.cpp
  simulation.cpp
  statistics.cpp
  ecosystem.cpp
)
add_library(sylva::ecosystem ALIAS sylva_ecosystem)
target_link_libraries(sylva_ecosystem
  PUBLIC sylva::core sylva::formats sylva::recipe
  PRIVATE sylva::dataset sylva::terrain_query OpenImageIO::OpenImageIO TBB::tbb sylva::warnings)

add_executable(sylva-ecosystem main.cpp)
target_link_libraries(sylva-ecosystem PRIVATE sylva::ecosystem CLI11::CLI11 sylva::warnings)
