configure_file(core/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/sylva/version.h @ONLY)

# ---- sylva::core: errors, YAML with locations, parameter tables, RNG streams, hashing,
#      atomic files, logging, progress, threads. Everything a stage stands on.
add_library(sylva_core STATIC
  core/error.cpp
  core/text.cpp
  core/yaml.cpp
  core/params.cpp
  core/hash.cpp
  core/atomic_file.cpp
  core/log.cpp
  core/progress.cpp
  core/threads.cpp
  core/signals.cpp
  core/frames.cpp
  core/path_names.cpp
  core/exr_header.cpp
)
add_library(sylva::core ALIAS sylva_core)
target_include_directories(sylva_core PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/..            # #include "pipeline/core/..."
  ${CMAKE_CURRENT_BINARY_DIR}/generated)    # #include "sylva/version.h"
target_link_libraries(sylva_core
  PUBLIC yaml-cpp::yaml-cpp glm::glm TBB::tbb nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::xxhash sylva::warnings)

# ---- sylva::formats: one header/source pair per on-disk format (FORMATS.md)
add_library(sylva_formats STATIC
  formats/binary_io.cpp
  formats/module_string.cpp
  formats/mesh_glb.cpp
  formats/tinygltf_impl.cpp
  formats/mesh_quantize.cpp
  formats/tangents.cpp
  formats/sizes_table.cpp
  formats/instance_list.cpp
  formats/plants_csv.cpp
)
add_library(sylva::formats ALIAS sylva_formats)
# tinygltf's own code, not ours: its warnings are not ours to fix, and the fuzz build leaves it
# uninstrumented, as Debian's libtinygltf.so was (the fuzzers explore Sylva's checks around it).
set_source_files_properties(formats/tinygltf_impl.cpp PROPERTIES
  COMPILE_OPTIONS "-w;$<$<BOOL:${SYLVA_BUILD_FUZZ}>:-fno-sanitize=all>")
target_link_libraries(sylva_formats PUBLIC sylva::core PRIVATE sylva::tinygltf meshoptimizer::meshoptimizer sylva::warnings)

# ---- sylva::recipe: the recipe schema (one parameter table per section)
add_library(sylva_recipe STATIC
  recipe/recipe.cpp
  recipe/species.cpp
  recipe/validate.cpp
  recipe/estimates.cpp
  recipe/dataset_checks.cpp
)
add_library(sylva::recipe ALIAS sylva_recipe)
target_link_libraries(sylva_recipe PUBLIC sylva::core PRIVATE sylva::warnings)

add_subdirectory(dataset)

foreach(sub mesh terrain scene farm driver materials)
  sylva_area_enabled(${sub} _on)
  if(_on AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
