# The dataset writers (stages/dataset, sylva-dataset): `ctest -R writers`.
if(NOT TARGET sylva::dataset_writers)
  return()
endif()
sylva_add_test(writers_tests
  SOURCES synthetic_shot.cpp writers_test.cpp
  LIBS sylva::dataset_writers OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath
       nlohmann_json::nlohmann_json glm::glm)
add_dependencies(writers_tests sylva-dataset)
# With the real colmap (skipped when it is not installed); the SfM test also needs the
# pipeline's executables (skipped when they are not built).
sylva_add_test(writers_colmap_tests
  SOURCES synthetic_shot.cpp colmap_tool_test.cpp
  LIBS OpenImageIO::OpenImageIO OpenEXR::OpenEXR Imath::Imath nlohmann_json::nlohmann_json glm::glm)
add_dependencies(writers_colmap_tests sylva-dataset)
