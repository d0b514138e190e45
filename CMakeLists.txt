cmake_minimum_required(VERSION 3.25)
project(sylva VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Procedural forests to Draco glTF and EXR datasets")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SYLVA_ENABLE_ASAN "Build with AddressSanitizer + UBSan" OFF)
option(SYLVA_ENABLE_TSAN "Build with ThreadSanitizer" OFF)
option(SYLVA_WERROR "Treat warnings as errors" OFF)
option(SYLVA_BUILD_TESTS "Build the tests" ON)
option(SYLVA_BUILD_BENCH "Build the benchmarks (tests/bench)" ON)
option(SYLVA_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
# Restricts the build to some areas (stage, pipeline sub-library and test folders of those
# names), e.g. -DSYLVA_ONLY="lsystem;mesh". Empty = everything. Core, formats and recipe
# are always built. Useful while one area is being changed and others do not configure.
set(SYLVA_ONLY "" CACHE STRING "Build only these areas (empty = all)")
function(sylva_area_enabled name out)
  if(SYLVA_ONLY STREQUAL "" OR name IN_LIST SYLVA_ONLY)
    set(${out} TRUE PARENT_SCOPE)
  else()
    set(${out} FALSE PARENT_SCOPE)
  endif()
endfunction()

# ---- warnings and sanitizers travel on an INTERFACE target every sylva target links
add_library(sylva_warnings INTERFACE)
add_library(sylva::warnings ALIAS sylva_warnings)
target_compile_options(sylva_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
                       $<$<BOOL:${SYLVA_WERROR}>:-Werror>)
# GCC 12 reports false -Wrestrict on `"literal" + std::string` (GCC bug 105651).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(sylva_warnings INTERFACE -Wno-restrict)
endif()
if(SYLVA_ENABLE_ASAN)
  target_compile_options(sylva_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(sylva_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(SYLVA_ENABLE_TSAN)
  target_compile_options(sylva_warnings INTERFACE -fsanitize=thread)
  target_link_options(sylva_warnings INTERFACE -fsanitize=thread)
endif()

# ---- dependencies (Debian 12 packages; see scripts/setup.sh)
find_package(yaml-cpp CONFIG REQUIRED)
if(NOT TARGET yaml-cpp::yaml-cpp)
  add_library(yaml-cpp::yaml-cpp ALIAS yaml-cpp)   # yaml-cpp 0.7 exports only `yaml-cpp`
endif()
find_package(glm CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)   # for the header only: see sylva::tinygltf below
find_package(draco CONFIG REQUIRED)
find_package(meshoptimizer CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(Imath CONFIG REQUIRED)
find_package(OpenImageIO CONFIG REQUIRED)
# Debian's OIIO 2.4.7 config lists /usr/include/opencv4, absent without libopencv-dev.
foreach(_p INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
  get_target_property(_v OpenImageIO::OpenImageIO ${_p})
  if(_v)
    list(FILTER _v EXCLUDE REGEX "opencv4")
    set_target_properties(OpenImageIO::OpenImageIO PROPERTIES ${_p} "${_v}")
  endif()
endforeach()
find_package(PkgConfig REQUIRED)
pkg_check_modules(xxhash REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(OSMesa IMPORTED_TARGET osmesa)
pkg_check_modules(stb IMPORTED_TARGET stb)
find_package(assimp CONFIG QUIET)
# tinygltf is compiled into sylva::formats (pipeline/formats/tinygltf_impl.cpp) instead of
# linking Debian's libtinygltf.so: libdraco.so.7 exports another tinygltf version's symbols,
# and a binary linking both bound its calls to libdraco's (heap corruption). Every file that
# includes <tiny_gltf.h> (only pipeline/formats) links this target, so all see the same class.
add_library(sylva_tinygltf INTERFACE)
add_library(sylva::tinygltf ALIAS sylva_tinygltf)
target_compile_definitions(sylva_tinygltf INTERFACE
  TINYGLTF_NO_STB_IMAGE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_link_libraries(sylva_tinygltf INTERFACE nlohmann_json::nlohmann_json)

set(SYLVA_VERSION ${PROJECT_VERSION})
# Every executable lands in build/bin so the driver finds the stage executables beside itself.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_subdirectory(pipeline)
add_subdirectory(stages)

if(SYLVA_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
