sylva_add_test(lsystem_tests
  SOURCES derivation_test.cpp grammar_errors_test.cpp stochastic_test.cpp species_test.cpp
          cli_test.cpp limits_test.cpp
  LIBS sylva::lsystem)
# The CLI tests run the executable.
add_dependencies(lsystem_tests sylva-lsystem)
