sylva_add_test(quadtree_tests
  SOURCES scene_format_test.cpp paged_scene_test.cpp lod_test.cpp quadtree_stage_test.cpp
    streamed_scene_test.cpp
  LIBS sylva::scene sylva::quadtree sylva::formats sylva::terrain_query sylva::terrain sylva::ground_cover)
