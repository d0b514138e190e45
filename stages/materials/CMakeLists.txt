# sylva-materials: the procedural material set (pipeline/materials) as a stage.
add_library(sylva_materials_stage STATIC stage.cpp)
add_library(sylva::materials_stage ALIAS sylva_materials_stage)
target_link_libraries(sylva_materials_stage
  PUBLIC sylva::core sylva::recipe sylva::materials
  PRIVATE sylva::dataset sylva::warnings)

add_executable(sylva-materials main.cpp)
target_link_libraries(sylva-materials PRIVATE sylva::materials_stage CLI11::CLI11 sylva::warnings)
