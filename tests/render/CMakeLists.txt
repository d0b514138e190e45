if(NOT TARGET sylva::render)
  return()
endif()
sylva_add_test(render_unit_tests
  SOURCES camera_test.cpp stdin_commands_test.cpp terrain_apron_test.cpp
  LIBS sylva::render)
sylva_add_test(render_image_tests
  SOURCES render_helpers.cpp analytic_test.cpp output_test.cpp determinism_test.cpp stdin_mode_test.cpp
          material_layers_test.cpp
  LIBS sylva::render OpenImageIO::OpenImageIO OpenEXR::OpenEXR nlohmann_json::nlohmann_json)
add_dependencies(render_image_tests sylva-render)
sylva_add_test(render_effects_unit_tests
  SOURCES effects_unit_test.cpp
  LIBS sylva::render)
sylva_add_test(render_effects_tests
  SOURCES render_helpers.cpp effects_test.cpp
  LIBS sylva::render OpenImageIO::OpenImageIO OpenEXR::OpenEXR)
add_dependencies(render_effects_tests sylva-render)
sylva_add_test(render_gallery_tests
  SOURCES gallery_scene_test.cpp
  LIBS sylva::render sylva::formats)
sylva_add_test(render_gl_tests
  SOURCES gl_hygiene_test.cpp
  LIBS sylva::render)
if(TARGET sylva::scene)
  sylva_add_test(render_scene_tests
    SOURCES render_helpers.cpp scene_adapter_test.cpp
    LIBS sylva::render sylva::scene sylva::formats OpenImageIO::OpenImageIO)
  add_dependencies(render_scene_tests sylva-render)
endif()
