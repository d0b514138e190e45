sylva_add_test(core_tests
  SOURCES params_test.cpp rng_test.cpp text_test.cpp atomic_file_test.cpp hash_test.cpp recipe_test.cpp frames_test.cpp exr_header_test.cpp yaml_test.cpp recipe_validation_test.cpp
          dataset_validate_test.cpp scratch_dir_test.cpp
  LIBS sylva::core sylva::recipe sylva::dataset OpenEXR::OpenEXR)
