# ---- sylva::driver: recipe → graph of stage invocations, fingerprints and manifests,
#      TBB scheduling of child processes, progress; the `sylva` executable is a thin main.
add_library(sylva_driver STATIC
  process.cpp
  engine.cpp
  board.cpp
  pipeline.cpp
  farm_commands.cpp
)
add_library(sylva::driver ALIAS sylva_driver)
target_link_libraries(sylva_driver
  PUBLIC sylva::core sylva::recipe TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE sylva::dataset sylva::formats sylva::farm sylva::scene sylva::warnings)

add_executable(sylva main.cpp)
target_link_libraries(sylva PRIVATE sylva::driver CLI11::CLI11 sylva::warnings)
