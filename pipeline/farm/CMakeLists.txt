# sylva::farm: render-farm submission (Slurm job arrays over the dataset folder).
add_library(sylva_farm STATIC farm.cpp)
add_library(sylva::farm ALIAS sylva_farm)
target_link_libraries(sylva_farm PUBLIC sylva::core PRIVATE sylva::dataset sylva::warnings)
