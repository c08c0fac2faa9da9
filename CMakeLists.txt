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
option(LODGLOBE_TSAN "Build with ThreadSanitizer (make test-tsan: the unit tests tagged [threads])" OFF)
option(LODGLOBE_BENCH "Build the benchmarks in tests/bench" ON)
# The libraries, the `lodglobe` executable and the unit tests only: no web/ (wasm refiner, browser
# client), deploy/, integration, tool, fuzz or bench targets and tests. `make test`'s sanitizer build
# (build-asan) uses it, so that its ctest runs exactly the unit tests.
option(LODGLOBE_UNIT_TESTS_ONLY "Configure only the libraries and the unit tests" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # base_dir: paths under the source tree are hashed relative to it, so a clone in another directory
  # (CI's fresh clone, a worktree) hits the objects another clone compiled.
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR} ${CCACHE_PROGRAM})
endif()

add_library(lodglobe_warnings INTERFACE)
target_compile_options(lodglobe_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>
  -Wno-deprecated-copy $<$<BOOL:${LODGLOBE_WERROR}>:-Werror>)
# -fno-sanitize-recover=all: every report aborts the process (UBSan's would otherwise only print),
# so that a test with a finding fails. float-cast-overflow (a double out of an integer's range
# converted to it: undefined) is in Clang's -fsanitize=undefined but not GCC's. The optimisation
# level comes from the build type; `make test` configures its sanitizer build with -O1 and no debug
# info (see the Makefile).
if(LODGLOBE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
  # GCC's -Wmaybe-uninitialized misfires on instrumented code (here: OpenMesh's PropertyT::push_back
  # copying a default-constructed VectorT, via libstdc++); the Release build keeps the warning.
  target_compile_options(lodglobe_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()
# ThreadSanitizer cannot be combined with ASan: a build of its own. The same GCC warning misfires
# under it (at -O1, on stream.cpp's fixed-size arrays filled in a loop).
if(LODGLOBE_TSAN)
  if(LODGLOBE_SANITIZE)
    message(FATAL_ERROR "LODGLOBE_TSAN and LODGLOBE_SANITIZE cannot be on in one build")
  endif()
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
  target_compile_options(lodglobe_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
endif()

find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED)
find_package(netCDF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(CGAL REQUIRED)
find_package(Catch2 REQUIRED)
find_package(draco REQUIRED)  # Debian libdraco-dev: target draco::draco
find_package(ZLIB REQUIRED)   # the server's gzip, the glb's PNG

enable_testing()
add_subdirectory(codec)
add_subdirectory(server)
add_subdirectory(tests)
if(NOT LODGLOBE_UNIT_TESTS_ONLY)
  add_subdirectory(web)
  add_subdirectory(deploy)
endif()
