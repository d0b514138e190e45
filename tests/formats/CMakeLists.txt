sylva_add_test(formats_tests
  SOURCES module_string_test.cpp mesh_glb_test.cpp
  LIBS sylva::formats)
