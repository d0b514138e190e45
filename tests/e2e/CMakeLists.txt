sylva_add_test(e2e_driver_tests
  SOURCES driver_engine_test.cpp driver_recipe_test.cpp driver_pipeline_test.cpp
    driver_species_textures_test.cpp driver_contract_test.cpp
  LIBS sylva::driver sylva::recipe)
# The driver tests run the real executables (they skip when a stage is not built).
foreach(exe sylva sylva-lsystem sylva-mesh sylva-terrain sylva-ecosystem sylva-quadtree sylva-materials sylva-export
    sylva-render)
  if(TARGET ${exe})
    add_dependencies(e2e_driver_tests ${exe})
  endif()
endforeach()
