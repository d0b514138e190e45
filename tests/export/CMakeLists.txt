sylva_add_test(export_tests
  SOURCES export_test.cpp scene_adapter_test.cpp
  LIBS sylva::export sylva::scene sylva_test_demo draco::draco meshoptimizer::meshoptimizer TBB::tbb)
add_dependencies(export_tests sylva-export)
# The 3D Tiles export (stages/export/tileset.h): ctest -R export_tiles
sylva_add_test(export_tiles_tests
  SOURCES tileset_test.cpp
  LIBS sylva::export sylva::scene sylva_test_demo)
add_dependencies(export_tiles_tests sylva-export)
# The far LOD of the tileset's inner tiles (stages/export/far_lod.h) on real trees: the
# sylva-lsystem executable expands a species, the mesh stage's library meshes it.
if(TARGET sylva_mesh AND TARGET sylva-lsystem)
  sylva_add_test(export_far_lod_tests
    SOURCES far_lod_test.cpp
    LIBS sylva::export sylva::mesh sylva::materials sylva::recipe sylva_test_demo TBB::tbb)
  add_dependencies(export_far_lod_tests sylva-lsystem)
endif()

# Real clients (gltf-validator, glTF-Transform, three.js in headless Chromium). Needs
#   npm install --prefix tests/export && npm install --prefix stages/export/viewer
#   apt-get install -y chromium
# and reports "skipped" (exit 77) when they are missing.
find_program(SYLVA_NODE node)
if(SYLVA_NODE)
  add_test(NAME export_clients
           COMMAND ${SYLVA_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/client_checks.js $<TARGET_FILE:sylva-export>
                   "" $<TARGET_FILE:sylva_test_scene>)
  set_tests_properties(export_clients PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
# 3d-tiles-renderer over three.js in headless Chromium and gltf-validator on every tile of
# the demo forest's tileset (depth 3, leaves at level 3).
if(SYLVA_NODE)
  set(_tiles ${CMAKE_CURRENT_BINARY_DIR}/tiles_clients)
  add_test(NAME export_tiles_clients
           COMMAND sh -c "rm -rf \"$3\" && \"$2\" demo \"$3/dataset\" >/dev/null && \"$1\" --scene \"$3/dataset/quadtree/scene.sylvascene\" --format 3dtiles --tiles 3 -o \"$3/tileset\" -q && \"$4\" \"$5\" \"$1\" \"$3/tileset\" \"$3/work\""
                   sh $<TARGET_FILE:sylva-export> $<TARGET_FILE:sylva_test_scene> ${_tiles}
                   ${SYLVA_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/tileset_check.js)
  set_tests_properties(export_tiles_clients PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
# The same real clients on what the default recipe makes: `sylva run recipes/default.yaml`
# up to the export (the driver reruns nothing when the dataset is current), then the
# validator, gltf-transform and three.js on its export/forest.glb.
if(SYLVA_NODE AND TARGET sylva)
  set(_dataset ${CMAKE_CURRENT_BINARY_DIR}/default_dataset)
  add_test(NAME export_clients_default_recipe
           COMMAND sh -c "\"$1\" run \"$2\" -o \"$3\" --skip render -q && SYLVA_CLIENT_DATASET=\"$3\" \"$4\" \"$5\" \"$6\""
                   sh $<TARGET_FILE:sylva> ${PROJECT_SOURCE_DIR}/recipes/default.yaml ${_dataset}
                   ${SYLVA_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/client_checks.js $<TARGET_FILE:sylva-export>)
  set_tests_properties(export_clients_default_recipe PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
endif()
