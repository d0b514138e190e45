# tests/support: the scratch folders of every test (scratch_dir.h); test scenes in the real
# formats (scene_writer.h), shared by the render and export tests, the benchmarks and the
# gallery scripts; and the sylva_test_scene tool that writes them for scripts. Added by
# tests/CMakeLists.txt before any test area.

# Linked into every sylva_add_test executable.
add_library(sylva_test_scratch STATIC scratch_dir.cpp)
target_include_directories(sylva_test_scratch PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sylva_test_scratch PUBLIC GTest::gtest PRIVATE sylva::warnings)

# The scenes need the scene format, which a SYLVA_ONLY build may leave out.
if(NOT TARGET sylva::scene)
  return()
endif()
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
