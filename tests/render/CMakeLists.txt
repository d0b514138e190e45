if(NOT TARGET sylva::render)
  return()
endif()
sylva_add_test(render_unit_tests
  SOURCES stdin_commands_test.cpp terrain_apron_test.cpp
  LIBS sylva::render)
sylva_add_test(render_effects_unit_tests
  SOURCES effects_unit_test.cpp
  LIBS sylva::render)
sylva_add_test(render_gallery_tests
  SOURCES gallery_scene_test.cpp
  LIBS sylva::render sylva::formats)
sylva_add_test(render_shadow_tests
  SOURCES shadow_cascades_test.cpp
  LIBS sylva::render)

# The tests below render real scene files (tests/support: the test scenes as datasets).
if(NOT TARGET sylva::scene)
  return()
endif()
sylva_add_test(render_camera_tests
  SOURCES camera_test.cpp
  LIBS sylva::render sylva_test_scenes)
sylva_add_test(render_image_tests
  SOURCES render_helpers.cpp analytic_test.cpp output_test.cpp determinism_test.cpp stdin_mode_test.cpp
          material_layers_test.cpp cameras_test.cpp relocation_test.cpp
  LIBS sylva::render sylva_test_scenes OpenImageIO::OpenImageIO OpenEXR::OpenEXR nlohmann_json::nlohmann_json)
add_dependencies(render_image_tests sylva-render)
sylva_add_test(render_effects_tests
  SOURCES render_helpers.cpp effects_test.cpp
  LIBS sylva::render sylva_test_scenes OpenImageIO::OpenImageIO OpenEXR::OpenEXR)
add_dependencies(render_effects_tests sylva-render)
sylva_add_test(render_gl_tests
  SOURCES gl_hygiene_test.cpp
  LIBS sylva::render sylva_test_scenes)
sylva_add_test(render_scene_tests
  SOURCES render_helpers.cpp scene_adapter_test.cpp mesh_format_image_test.cpp streaming_test.cpp
  LIBS sylva::render sylva::scene sylva::formats sylva_test_scenes OpenImageIO::OpenImageIO)
add_dependencies(render_scene_tests sylva-render)
# Path cameras (issue 18): the walk and the spline in-process, sylva-render with a path
# shot, and the walk on the real recipes/ci.yaml scene (skipped when the stages are not built).
sylva_add_test(render_camera_path_tests
  SOURCES render_helpers.cpp camera_path_test.cpp
  LIBS sylva::render sylva_test_scenes OpenImageIO::OpenImageIO OpenEXR::OpenEXR nlohmann_json::nlohmann_json)
foreach(exe sylva-render sylva sylva-lsystem sylva-mesh sylva-terrain sylva-ecosystem sylva-quadtree)
  if(TARGET ${exe})
    add_dependencies(render_camera_path_tests ${exe})
  endif()
endforeach()
