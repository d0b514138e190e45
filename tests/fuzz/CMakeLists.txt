# Fuzz targets, one per parser and reader (STYLE.md "Files"; tests/fuzz/README.md lists them
# with what each checks). Configure with -DSYLVA_BUILD_FUZZ=ON.
# With clang they are libFuzzer binaries (ASan + UBSan, the parsing libraries instrumented
# for coverage); with another compiler they are replay drivers that run each file given on
# the command line once, so the targets still build and their seed corpora still run.
# CTest runs each briefly as fuzz.<target> (label `fuzz`) and replays the reproducers of
# past findings, tests/fuzz/regressions/<target>/, as fuzz.<target>.regressions. Longer:
#   tests/fuzz/run_fuzzers.sh BUILD_DIR [SECONDS_PER_TARGET]
#   scripts/soak.sh MINUTES...          (ASan + UBSan soak and a kill/resume loop)
# A target is built only when its libraries are configured: -DSYLVA_ONLY="lsystem;materials;fuzz"
# configures all of them (core, formats and recipe are always configured).
set(SYLVA_FUZZ_SECONDS 5 CACHE STRING "seconds each fuzz target runs under ctest")
# A finding is also an input that runs over 10 s, grows the process past 2 GB, or asks for
# one allocation over 512 MB (from inputs of a few KB: a size taken from the file unchecked).
set(_limits -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512)
set(_libfuzzer OFF)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_libfuzzer ON)
  foreach(lib sylva_core sylva_formats sylva_recipe sylva_lsystem sylva_materials)
    if(TARGET ${lib})
      target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                             -fno-sanitize-recover=undefined)
    endif()
  endforeach()
endif()

function(sylva_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  foreach(lib ${F_LIBS})
    if(NOT TARGET ${lib})
      message(STATUS "fuzz: ${name} not built (${lib} is not configured)")
      return()
    endif()
  endforeach()
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS} sylva::warnings)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(regressions ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  if(_libfuzzer)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                           -fno-sanitize-recover=undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    # New inputs go to a scratch corpus in the build tree; the seeds are read-only.
    add_test(NAME fuzz.${name}
             COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                     $<TARGET_FILE:${name}> -max_total_time=${SYLVA_FUZZ_SECONDS} ${_limits}
                     ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name} ${corpus})
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
    if(EXISTS ${regressions})
      # -runs=0: run every file of the folder once, no mutation.
      add_test(NAME fuzz.${name}.regressions
               COMMAND $<TARGET_FILE:${name}> -runs=0 ${_limits} ${regressions})
    endif()
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz.${name} COMMAND $<TARGET_FILE:${name}> ${corpus})
    if(EXISTS ${regressions})
      add_test(NAME fuzz.${name}.regressions COMMAND $<TARGET_FILE:${name}> ${regressions})
    endif()
  endif()
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz)
  if(EXISTS ${regressions})
    set_tests_properties(fuzz.${name}.regressions PROPERTIES LABELS fuzz TIMEOUT 120)
  endif()
endfunction()

# L-system grammar and rule parsers (stages/lsystem).
sylva_add_fuzzer(fuzz_lsystem_grammar SOURCES fuzz_lsystem_grammar.cpp LIBS sylva::lsystem)
sylva_add_fuzzer(fuzz_lsystem_rule SOURCES fuzz_lsystem_rule.cpp LIBS sylva::lsystem)
# On-disk formats (pipeline/formats, pipeline/scene, pipeline/terrain, pipeline/materials).
sylva_add_fuzzer(fuzz_module_string SOURCES fuzz_module_string.cpp LIBS sylva::formats)
sylva_add_fuzzer(fuzz_instance_list SOURCES fuzz_instance_list.cpp LIBS sylva::formats)
sylva_add_fuzzer(fuzz_mesh_glb SOURCES fuzz_mesh_glb.cpp LIBS sylva::formats)
sylva_add_fuzzer(fuzz_sizes_table SOURCES fuzz_sizes_table.cpp LIBS sylva::formats)
if(EXISTS ${PROJECT_SOURCE_DIR}/pipeline/formats/plants_csv.cpp)
  sylva_add_fuzzer(fuzz_plants_csv SOURCES fuzz_plants_csv.cpp LIBS sylva::formats)
endif()
# The scene and heightmap readers are compiled in from their source files rather than by
# linking sylva::scene / sylva::terrain_query: those libraries also hold the terrain noise
# kernels (pipeline/terrain/noise.cpp), which are not needed here and are slow to build.
sylva_add_fuzzer(fuzz_scene
  SOURCES fuzz_scene.cpp ${PROJECT_SOURCE_DIR}/pipeline/scene/scene.cpp
          ${PROJECT_SOURCE_DIR}/pipeline/scene/paged.cpp
          ${PROJECT_SOURCE_DIR}/pipeline/terrain/quadtree_grid.cpp
  LIBS sylva::formats meshoptimizer::meshoptimizer)
# The farm generation's part records (scene pages, terrain tiles).
sylva_add_fuzzer(fuzz_parts
  SOURCES fuzz_parts.cpp ${PROJECT_SOURCE_DIR}/stages/quadtree/part_record.cpp
          ${PROJECT_SOURCE_DIR}/stages/terrain/tile_part_record.cpp
  LIBS sylva::formats)
sylva_add_fuzzer(fuzz_heightmap_exr
  SOURCES fuzz_heightmap_exr.cpp ${PROJECT_SOURCE_DIR}/pipeline/terrain/heightfield.cpp
  LIBS sylva::core OpenEXR::OpenEXR)
sylva_add_fuzzer(fuzz_materials SOURCES fuzz_materials.cpp LIBS sylva::materials)
# Recipe YAML with includes and species files (pipeline/recipe).
sylva_add_fuzzer(fuzz_recipe SOURCES fuzz_recipe.cpp LIBS sylva::recipe)
# Camera keyframe files. read_camera_path lives in the render stage's library, which needs
# OSMesa, GL and the shaders; its source file needs only sylva::core, so it is compiled in
# (the one render-scene function its random cameras call is stubbed in the target).
sylva_add_fuzzer(fuzz_camera_path
  SOURCES fuzz_camera_path.cpp ${PROJECT_SOURCE_DIR}/stages/render/camera.cpp
  LIBS sylva::core sylva::formats)
