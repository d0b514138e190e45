# Format tests (STYLE.md "Files"): round trip, golden files (tests/data/), every truncated
# prefix and corrupted byte. Parts that need a library outside formats (scene, terrain,
# materials) are compiled in when that library is configured.
sylva_add_test(formats_tests
  SOURCES module_string_test.cpp mesh_glb_test.cpp golden_test.cpp truncation_test.cpp
          reader_limits_test.cpp
  LIBS sylva::formats)
# Writes the golden files (never overwrites): build/bin/make_golden tests/data
add_executable(make_golden make_golden.cpp)
target_link_libraries(make_golden PRIVATE sylva::formats sylva::warnings)
foreach(pair "scene;SCENE" "terrain_query;TERRAIN" "materials;MATERIALS")
  list(GET pair 0 lib)
  list(GET pair 1 flag)
  if(TARGET sylva::${lib})
    foreach(exe formats_tests make_golden)
      target_link_libraries(${exe} PRIVATE sylva::${lib})
      target_compile_definitions(${exe} PRIVATE SYLVA_HAVE_${flag}=1)
    endforeach()
  endif()
endforeach()

# The compact mesh format on real meshes: the shipped species through the real chain
# (sylva-lsystem executable + mesh library), real terrain tiles, real glTF clients
# (tests/formats/mesh_clients.mjs; npm install --prefix tests/export).
if(TARGET sylva::mesh AND TARGET sylva::terrain AND TARGET sylva-lsystem)
  sylva_add_test(formats_mesh_tests
    SOURCES mesh_precision_test.cpp
    LIBS sylva::mesh sylva::terrain sylva::formats TBB::tbb)
  add_dependencies(formats_mesh_tests sylva-lsystem)
endif()
