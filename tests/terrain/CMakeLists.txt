sylva_add_test(terrain_tests
  SOURCES terrain_query_test.cpp terrain_tiles_test.cpp terrain_ground_cover_test.cpp
          terrain_instance_list_test.cpp
  LIBS sylva::terrain sylva::terrain_query sylva::formats TBB::tbb)

