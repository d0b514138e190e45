sylva_add_test(materials_tests
  SOURCES textures_test.cpp sky_test.cpp material_set_test.cpp
  LIBS sylva::materials sylva::core OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json)
# Not a test: writes the contact sheet (tests/materials/gallery/materials.png) and HDRI sun
# markers for looking at the outputs: materials_gallery OUT.png [HDRI_DIR MARKER_DIR].
add_executable(materials_gallery gallery_main.cpp)
target_link_libraries(materials_gallery PRIVATE sylva::materials sylva::recipe sylva::warnings)
# Runs the built sylva-materials (SYLVA_BIN_DIR) on small recipes.
if(TARGET sylva-materials)
  sylva_add_test(materials_stage_tests
    SOURCES materials_stage_test.cpp
    LIBS sylva::materials sylva::recipe sylva::core)
  add_dependencies(materials_stage_tests sylva-materials)
endif()
