cmake_minimum_required(VERSION 3.25)
project(skylane VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
  set(CMAKE_C_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake /usr/share/cmake/geographiclib)
include(SkylaneDependencies)

# One place for the floating-point and warning flags (determinism: no FMA contraction).
add_library(skylane_flags INTERFACE)
target_compile_options(skylane_flags INTERFACE -ffp-contract=off -fno-fast-math -Wall -Wextra -Wno-unused-parameter)

# Real public data lives beside the repository, never inside it.
set(SKYLANE_SHARED_DATA "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "shared test data folder")

enable_testing()
add_subdirectory(idl)
add_subdirectory(planner)
add_subdirectory(traffic)
add_subdirectory(sim)
add_subdirectory(tests)
option(SKYLANE_BUILD_BENCH "build the benchmarks" ON)
if(SKYLANE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
