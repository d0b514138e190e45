# sylva-export: glTF 2.0 forest (Draco, EXT_mesh_gpu_instancing, MSFT_lod, metadata).
find_package(ZLIB REQUIRED)

add_library(sylva_export STATIC
  codecs.cpp
  export.cpp
  export_scene.cpp
  far_lod.cpp
  scene_adapter.cpp
  stage.cpp
  tileset.cpp
  view_server.cpp
)
add_library(sylva::export ALIAS sylva_export)
target_include_directories(sylva_export PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sylva_export
  PUBLIC sylva::core sylva::formats sylva::recipe
  PRIVATE sylva::scene sylva::materials sylva::dataset draco::draco meshoptimizer::meshoptimizer
          OpenImageIO::OpenImageIO sylva::warnings)

add_executable(sylva-export main.cpp)
target_link_libraries(sylva-export PRIVATE sylva::export CLI11::CLI11 sylva::warnings)
target_compile_definitions(sylva-export PRIVATE
  SYLVA_VIEWER_DIR="${CMAKE_CURRENT_SOURCE_DIR}/viewer")
