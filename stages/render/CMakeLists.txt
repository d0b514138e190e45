# sylva-render: headless deferred renderer (OSMesa/llvmpipe by default, EGL optional).
if(NOT OSMesa_FOUND)
  message(WARNING "osmesa not found: sylva-render is not built (apt install libosmesa6-dev)")
  return()
endif()
find_package(OpenGL COMPONENTS EGL QUIET)   # OpenGL::EGL: optional --backend egl

# ---- GL loader: glad2 generated at build time (--reproducible: no network)
set(SYLVA_GLAD_DIR ${CMAKE_CURRENT_BINARY_DIR}/glad)
add_custom_command(
  OUTPUT ${SYLVA_GLAD_DIR}/src/gl.c ${SYLVA_GLAD_DIR}/include/glad/gl.h
  COMMAND glad --quiet --reproducible --api gl:core=4.5 --extensions= --out-path ${SYLVA_GLAD_DIR} c
  COMMENT "Generating the GL 4.5 core loader (glad2)")
add_library(sylva_glad STATIC ${SYLVA_GLAD_DIR}/src/gl.c)
target_include_directories(sylva_glad SYSTEM PUBLIC ${SYLVA_GLAD_DIR}/include)
set_target_properties(sylva_glad PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- shaders/ embedded into a generated .cpp
file(GLOB SYLVA_SHADER_FILES CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/shaders/*.vert ${PROJECT_SOURCE_DIR}/shaders/*.frag
     ${PROJECT_SOURCE_DIR}/shaders/*.glsl)
set(SYLVA_SHADER_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/shader_sources.cpp)
add_custom_command(
  OUTPUT ${SYLVA_SHADER_CPP}
  COMMAND ${CMAKE_COMMAND} -DSHADER_DIR=${PROJECT_SOURCE_DIR}/shaders -DOUTPUT=${SYLVA_SHADER_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${SYLVA_SHADER_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding shaders/")

add_library(sylva_render STATIC
  ${SYLVA_SHADER_CPP}
  gl_context.cpp
  gl_util.cpp
  render_scene.cpp
  materials.cpp
  material_layers.cpp
  gallery_scene.cpp
  camera.cpp
  terrain_apron.cpp
  environment.cpp
  passes.cpp
  renderer.cpp
  frame_output.cpp
  render.cpp
)
add_library(sylva::render ALIAS sylva_render)
target_include_directories(sylva_render PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sylva_render
  PUBLIC sylva::core sylva::formats sylva::recipe sylva::dataset glm::glm
  PRIVATE sylva_glad PkgConfig::OSMesa OpenEXR::OpenEXR Imath::Imath OpenImageIO::OpenImageIO
          sylva::warnings)
# The quadtree stage's scene (pipeline/scene) → RenderScene + per-frame node selection.
if(TARGET sylva::scene)
  target_sources(sylva_render PRIVATE scene_adapter.cpp)
  target_link_libraries(sylva_render PRIVATE sylva::scene TBB::tbb)
  target_compile_definitions(sylva_render PRIVATE SYLVA_HAVE_SCENE=1)
endif()
# pipeline/materials: the sun estimated from the HDRI (render.sun.from_hdri)
if(TARGET sylva::materials)
  target_link_libraries(sylva_render PRIVATE sylva::materials)
  target_compile_definitions(sylva_render PRIVATE SYLVA_HAVE_MATERIALS=1)
endif()
if(TARGET OpenGL::EGL)
  target_link_libraries(sylva_render PRIVATE OpenGL::EGL)
  target_compile_definitions(sylva_render PRIVATE SYLVA_HAVE_EGL=1)
endif()

add_executable(sylva-render main.cpp)
target_link_libraries(sylva-render PRIVATE sylva::render CLI11::CLI11 sylva::warnings)
