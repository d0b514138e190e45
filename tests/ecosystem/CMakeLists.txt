sylva_add_test(ecosystem_tests
  SOURCES ecosystem_test.cpp ecosystem_cli_test.cpp
  LIBS sylva::ecosystem sylva::terrain_query OpenImageIO::OpenImageIO TBB::tbb)
if(TARGET sylva-ecosystem)
  add_dependencies(ecosystem_tests sylva-ecosystem)
endif()
