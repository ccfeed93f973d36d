cmake_minimum_required(VERSION 3.20)
project(mien VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" MIEN_TOPLEVEL)

option(MIEN_BUILD_STUDIO "ImGui+OpenGL studio app" ON)
option(MIEN_BUILD_TESTS "GoogleTest suite" ${MIEN_TOPLEVEL})
option(MIEN_BUILD_BENCH "Google Benchmark binary" ${MIEN_TOPLEVEL})
option(MIEN_STRICT "Warnings are errors" OFF)
option(MIEN_BUILD_FUZZ "libFuzzer targets in tests/fuzz (clang; see scripts/fuzz)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nanoflann REQUIRED)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# A compiler cache when there is one (checkouts side by side share it: set base_dir).
find_program(MIEN_CCACHE ccache)
if(MIEN_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${MIEN_CCACHE})
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(MIEN_STRICT)
  add_compile_options(-Werror)
endif()

# The core: the whole pipeline, no GL, no ImGui. One folder per pipeline step.
file(GLOB MIEN_CORE_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/mien/*/*.cpp)
list(FILTER MIEN_CORE_SOURCES EXCLUDE REGEX "/src/mien/landmarks/")  # dlib: its own target below
list(FILTER MIEN_CORE_SOURCES EXCLUDE REGEX "/src/mien/import/")  # heavy readers: mien_import
add_library(mien_core STATIC ${MIEN_CORE_SOURCES})
add_library(mien::core ALIAS mien_core)
target_include_directories(mien_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(mien_core PUBLIC Eigen3::Eigen nanoflann::nanoflann ZLIB::ZLIB nlohmann_json::nlohmann_json Threads::Threads)
# The source folder is a last-resort data location, compiled into paths.cpp alone (so moving
# the tree or sharing a compiler cache across checkouts recompiles one file).
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/mien/core/paths.cpp PROPERTIES
  COMPILE_DEFINITIONS MIEN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Face landmarks (dlib's HOG detector + 68-point predictor) and image files (stb): kept out of
# the core; dlib is included by landmarks.cpp and hog_scan.cpp alone.
find_package(dlib REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
add_library(mien_landmarks STATIC ${PROJECT_SOURCE_DIR}/src/mien/landmarks/landmarks.cpp ${PROJECT_SOURCE_DIR}/src/mien/landmarks/hog_scan.cpp
  ${PROJECT_SOURCE_DIR}/src/mien/landmarks/mesh_landmarks.cpp ${PROJECT_SOURCE_DIR}/src/mien/landmarks/image_io.cpp
  ${PROJECT_SOURCE_DIR}/src/mien/landmarks/exif.cpp)
add_library(mien::landmarks ALIAS mien_landmarks)
target_link_libraries(mien_landmarks PUBLIC mien::core PRIVATE dlib::dlib PkgConfig::STB)
# dlib's HOG scan (its simd8f features and filters, in hog_scan.cpp's templates) runs 8
# floats wide with AVX2, emulated by two SSE2 halves without: the fallback scans of a 1-MP image
# 206 -> 127 ms CPU, the ordinary detection 29 -> 23 (docs/PHOTO.md, Session 21b). On when the
# build host runs AVX2 (for a build meant for older machines: -DMIEN_AVX2=OFF). No FMA and no
# contraction: the same products and sums as the SSE2 build. That file alone, and no Eigen in it:
# Eigen 3.4 built for AVX aligns its heap blocks to 32 bytes its own way, and a matrix made there
# and freed in a file built without crashed (EIGEN_MAX_ALIGN_BYTES=16 does not change that).
include(CheckCXXSourceRuns)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  check_cxx_source_runs("int main() { return __builtin_cpu_supports(\"avx2\") ? 0 : 1; }" MIEN_HOST_AVX2)
endif()
option(MIEN_AVX2 "Compile hog_scan.cpp (dlib's HOG scan) for AVX2" ${MIEN_HOST_AVX2})
if(MIEN_AVX2)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/mien/landmarks/hog_scan.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
endif()

# Mesh import (glTF through tinygltf, FBX/DAE/PLY/… through assimp): its own target, so the
# core never links them; the CLI, the studio and the tests do.
find_package(TinyGLTF REQUIRED)
find_package(assimp REQUIRED)
file(GLOB MIEN_IMPORT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/mien/import/*.cpp)
add_library(mien_import STATIC ${MIEN_IMPORT_SOURCES})
add_library(mien::import ALIAS mien_import)
target_link_libraries(mien_import PUBLIC mien::core PRIVATE TinyGLTF::TinyGLTF assimp::assimp)

# The command line.
file(GLOB MIEN_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/cli/*.cpp)
add_executable(mien ${MIEN_CLI_SOURCES})
target_link_libraries(mien PRIVATE mien::core mien::landmarks mien::import CLI11::CLI11)
# FAISS (optional) for `mien bench --scale` only: linked into the CLI, never into the core.
option(MIEN_WITH_FAISS "Compare against FAISS in mien bench --scale, if found" ON)
if(MIEN_WITH_FAISS)
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    find_package(faiss CONFIG QUIET)
  endif()
  if(faiss_FOUND)
    target_link_libraries(mien PRIVATE faiss OpenMP::OpenMP_CXX)
    target_compile_definitions(mien PRIVATE MIEN_HAVE_FAISS)
  else()
    message(STATUS "FAISS not found: mien bench --scale runs without the FAISS rows")
  endif()
endif()

if(MIEN_BUILD_STUDIO)
  add_subdirectory(apps/studio)
endif()

if(MIEN_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(MIEN_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  file(GLOB MIEN_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
  add_executable(mien_bench ${MIEN_BENCH_SOURCES})
  target_link_libraries(mien_bench PRIVATE mien::core mien::landmarks mien::import benchmark::benchmark)
endif()

if(MIEN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB MIEN_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/*_test.cpp)
  add_executable(mien_tests ${MIEN_TEST_SOURCES})
  target_link_libraries(mien_tests PRIVATE mien::core mien::landmarks mien::import GTest::gtest GTest::gtest_main)
  # tinygltf: an independent loader that checks mien's glTF writer (tests only).
  target_link_libraries(mien_tests PRIVATE TinyGLTF::TinyGLTF)
  # assimp: the reference mien's own PLY reader is checked against (tests only).
  target_link_libraries(mien_tests PRIVATE assimp::assimp)
  target_compile_definitions(mien_tests PRIVATE MIEN_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                             MIEN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(mien_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  # Command-line tests: real binaries on the real default data.
  file(GLOB MIEN_CLI_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/cli/*.sh)
  # Consumer tests: Blender and three.js load what mien exports (skip, 77, when not installed).
  file(GLOB MIEN_CONSUMER_TESTS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/consumers/*.sh)
  foreach(t ${MIEN_CONSUMER_TESTS})
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME consumer_${name} COMMAND bash ${t} $<TARGET_FILE:mien> ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
    set_tests_properties(consumer_${name} PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  endforeach()
  foreach(t ${MIEN_CLI_TESTS})
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME cli_${name} COMMAND bash ${t} $<TARGET_FILE:mien> ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
    set_tests_properties(cli_${name} PROPERTIES TIMEOUT 900)
  endforeach()
endif()
