# tests/support: test scenes in the real formats (scene_writer.h), shared by the render and
# export tests, the benchmarks and the gallery scripts; and the sylva_test_scene tool that
# writes them for scripts. Added by the first test area that needs it (tests/render,
# tests/export).
add_library(sylva_test_scenes STATIC scene_writer.cpp render_scenes.cpp)
target_include_directories(sylva_test_scenes PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sylva_test_scenes
  PUBLIC sylva::scene sylva::formats sylva::dataset sylva::core glm::glm
  PRIVATE sylva::warnings)

# sylva-export's synthetic forest (ExportScene in memory, or as a dataset with textures)
if(TARGET sylva::export AND TARGET sylva::materials)
  find_package(ZLIB REQUIRED)
  add_library(sylva_test_demo STATIC demo_forest.cpp)
  target_link_libraries(sylva_test_demo
    PUBLIC sylva_test_scenes sylva::export
    PRIVATE sylva::materials ZLIB::ZLIB sylva::warnings)
endif()

add_executable(sylva_test_scene write_test_scene.cpp)
target_link_libraries(sylva_test_scene PRIVATE sylva_test_scenes sylva::warnings)
if(TARGET sylva_test_demo)
  target_link_libraries(sylva_test_scene PRIVATE sylva_test_demo)
  target_compile_definitions(sylva_test_scene PRIVATE SYLVA_TEST_DEMO=1)
endif()
