# Tests mirror the source tree; each area is a folder with its own CMakeLists.txt and
# registers its GoogleTest cases under the area's name, so `ctest -R lsystem` selects them.
function(sylva_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} sylva_test_scratch GTest::gtest GTest::gtest_main
                                        sylva::warnings)
  target_compile_definitions(${name} PRIVATE
    SYLVA_SOURCE_DIR="${PROJECT_SOURCE_DIR}" SYLVA_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES ENVIRONMENT "SYLVA_BIN_DIR=${PROJECT_BINARY_DIR}/bin")
endfunction()

add_subdirectory(support)
foreach(area core formats dataset lsystem mesh terrain ecosystem quadtree render export farm e2e materials writers)
  set(_on TRUE)
  if(NOT area MATCHES "^(core|formats|dataset)$")
    sylva_area_enabled(${area} _on)
  endif()
  if(_on AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
sylva_area_enabled(bench _bench_on)
if(SYLVA_BUILD_BENCH AND _bench_on AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
sylva_area_enabled(fuzz _fuzz_on)
if(SYLVA_BUILD_FUZZ AND _fuzz_on AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
