# sylva-dataset: the dataset writers of a rendered shot (COLMAP, nerfstudio, masks, COCO, flow).
# The library is sylva::dataset_writers: sylva::dataset is the dataset layout (pipeline/dataset).
find_package(PNG REQUIRED)  # libpng directly: OpenImageIO's 260 shared libraries take 0.3 s to load

add_library(sylva_dataset_writers STATIC
  geometry.cpp
  outputs.cpp
  run.cpp
  shot_io.cpp
)
add_library(sylva::dataset_writers ALIAS sylva_dataset_writers)
target_include_directories(sylva_dataset_writers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sylva_dataset_writers
  PUBLIC sylva::core sylva::formats sylva::recipe sylva::dataset glm::glm
  PRIVATE OpenEXR::OpenEXR Imath::Imath PNG::PNG TBB::tbb nlohmann_json::nlohmann_json
          sylva::warnings)

add_executable(sylva-dataset main.cpp)
target_link_libraries(sylva-dataset PRIVATE sylva::dataset_writers CLI11::CLI11 sylva::warnings)
