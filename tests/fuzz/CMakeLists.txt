# Fuzz targets, one per parser (STYLE.md "Files"). Configure with -DSYLVA_BUILD_FUZZ=ON.
# With clang they are libFuzzer binaries (ASan + UBSan, the parsing libraries instrumented
# for coverage); with another compiler they are replay drivers that run each file given on
# the command line once, so the targets still build and their seed corpora still run.
# CTest runs each briefly as fuzz.<target> (label `fuzz`); for longer runs:
#   tests/fuzz/run_fuzzers.sh BUILD_DIR [SECONDS_PER_TARGET]
set(SYLVA_FUZZ_SECONDS 5 CACHE STRING "seconds each fuzz target runs under ctest")
set(_libfuzzer OFF)
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_libfuzzer ON)
  foreach(lib sylva_core sylva_formats sylva_lsystem)
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                           -fno-sanitize-recover=undefined)
  endforeach()
endif()

function(sylva_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_LIBS} sylva::warnings)
  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(_libfuzzer)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined
                           -fno-sanitize-recover=undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    # New inputs go to a scratch corpus in the build tree; the seeds are read-only.
    add_test(NAME fuzz.${name}
             COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                     $<TARGET_FILE:${name}> -max_total_time=${SYLVA_FUZZ_SECONDS} -timeout=10
                     -rss_limit_mb=2048 ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name} ${corpus})
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/corpus_${name})
  else()
    target_sources(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/replay_main.cpp)
    add_test(NAME fuzz.${name} COMMAND $<TARGET_FILE:${name}> ${corpus})
  endif()
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz)
endfunction()

sylva_add_fuzzer(fuzz_lsystem_grammar SOURCES fuzz_lsystem_grammar.cpp LIBS sylva::lsystem)
sylva_add_fuzzer(fuzz_lsystem_rule SOURCES fuzz_lsystem_rule.cpp LIBS sylva::lsystem)
sylva_add_fuzzer(fuzz_module_string SOURCES fuzz_module_string.cpp LIBS sylva::formats)
