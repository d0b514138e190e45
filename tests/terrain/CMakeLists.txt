sylva_add_test(terrain_tests
  SOURCES terrain_query_test.cpp terrain_tiles_test.cpp terrain_ground_cover_test.cpp
          terrain_instance_list_test.cpp terrain_noise_batch_test.cpp
          terrain_cover_on_demand_test.cpp
  LIBS sylva::terrain sylva::ground_cover sylva::terrain_query sylva::formats TBB::tbb)

# The bitwise references in terrain_noise_batch_test repeat the kernels' arithmetic: unfused.
target_compile_options(terrain_tests PRIVATE -ffp-contract=off)
