cmake_minimum_required(VERSION 3.18)
project(auvslam VERSION 0.1.0 LANGUAGES CXX)

# Results must depend on code and config only: no -march=native, no
# algorithm-switching options. Release is -O2 (not -O3) to keep Ceres
# translation units fast to compile; both give the same numerics here.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# AUVSLAM_SANITIZE: every target built and linked with AddressSanitizer and
# UndefinedBehaviorSanitizer (the README test command runs the suite so).
# UB findings abort, so a test that triggers one fails.
option(AUVSLAM_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# AUVSLAM_FUZZ: libFuzzer targets in tests/fuzz (clang only), with the
# readers' sources instrumented for coverage (tests/fuzz/CMakeLists.txt).
# Without it the same targets are built with a replay driver that runs their
# corpora as ordinary tests.
option(AUVSLAM_FUZZ "Build the fuzz targets with libFuzzer (clang)" OFF)
# AUVSLAM_UNITY_BUILD: the libraries compile as unity translation units of
# AUVSLAM_UNITY_BATCH sources (cmake/AuvslamHelpers.cmake, auvslam_unity).
# The same code in fewer translation units: the outputs are the same bytes
# (ISO C++, no fast-math, no FMA target, so inlining cannot change a double;
# tools/check_identical.sh). OFF rebuilds only the edited file.
option(AUVSLAM_UNITY_BUILD "Compile each library as unity translation units" ON)
set(AUVSLAM_UNITY_BATCH 8 CACHE STRING
    "Sources per unity translation unit (0: one per library)")
if(AUVSLAM_SANITIZE)
  set(AUVSLAM_SANITIZER_FLAGS
      -fsanitize=address,undefined -fno-sanitize-recover=all
      -fno-omit-frame-pointer)
  add_compile_options(${AUVSLAM_SANITIZER_FLAGS})
  add_link_options(${AUVSLAM_SANITIZER_FLAGS})
endif()
if(AUVSLAM_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "AUVSLAM_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++-14)")
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED COMPONENTS SuiteSparse)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
# GDAL 3.6 (Debian libgdal-dev ships a CMake package config): only
# datasets/raster.cc includes it (and the tests that make rasters).
find_package(GDAL 3.6 CONFIG REQUIRED)

# nanoflann 1.4 ships a CMake config, but only the header is needed; it is
# wrapped in one adapter file (frontend/kdtree.h), never included elsewhere.
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
# CHOLMOD has no CMake config in SuiteSparse 5.12.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)

include(CTest)
include(cmake/AuvslamHelpers.cmake)

add_subdirectory(datasets)
add_subdirectory(filters)
add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(tools)
include(cmake/AuvslamInstall.cmake)
if(BUILD_TESTING)
  add_subdirectory(tests)
  add_subdirectory(tests/fuzz)
endif()
