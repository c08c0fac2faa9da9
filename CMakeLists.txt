cmake_minimum_required(VERSION 3.25)
project(lodglobe VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the builder runs on millions of vertices, debug builds are 10x slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(LODGLOBE_WERROR "Treat warnings as errors (on in CI)" OFF)
option(LODGLOBE_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(LODGLOBE_BENCH "Build the benchmarks in tests/bench" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

add_library(lodglobe_warnings INTERFACE)
target_compile_options(lodglobe_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
  -Wno-deprecated-copy $<$<BOOL:${LODGLOBE_WERROR}>:-Werror>)
if(LODGLOBE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(netCDF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CGAL REQUIRED)
find_package(Catch2 REQUIRED)
find_package(draco REQUIRED)  # Debian libdraco-dev: target draco::draco

enable_testing()
add_subdirectory(codec)
add_subdirectory(server)
add_subdirectory(tests)
add_subdirectory(web)
add_subdirectory(deploy)
