# Meshing stage tests. The species tests run the real chain: the sylva-lsystem executable
# (from SYLVA_BIN_DIR) expands each species file, the mesh library builds the LODs, and
# Khronos' gltf-validator (tests/validators, `npm install --prefix tests/validators`)
# checks the .glb files.
sylva_add_test(mesh_tests
  SOURCES turtle_test.cpp tree_mesh_test.cpp species_test.cpp cli_test.cpp
  LIBS sylva::mesh sylva::dataset TBB::tbb)
add_dependencies(mesh_tests sylva-lsystem sylva-mesh)
