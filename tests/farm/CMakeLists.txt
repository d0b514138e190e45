sylva_add_test(farm_tests SOURCES farm_test.cpp LIBS sylva::farm)
# A real single-node Slurm (scripts/slurm-local.sh); skipped (77) where it cannot start.
add_test(NAME farm.slurm_e2e
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_e2e.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(farm.slurm_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
  RESOURCE_LOCK slurm_local)
# Farm-parallel generation: scene parts as an array, one cancelled and resumed.
add_test(NAME farm.slurm_parts_e2e
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_parts_e2e.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(farm.slurm_parts_e2e PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900
  RESOURCE_LOCK slurm_local)
