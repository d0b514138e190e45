sylva_add_test(formats_tests
  SOURCES module_string_test.cpp
  LIBS sylva::formats)
