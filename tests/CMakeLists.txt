include(Catch)
add_executable(lodglobe_unit_tests
  unit/main.cpp
  unit/test_local_analysis.cpp
  unit/test_retriangulate.cpp
  unit/test_hierarchy.cpp
  unit/test_mesh_check.cpp
  unit/test_icosphere.cpp
  unit/test_grid.cpp
  unit/test_grid_gtx.cpp
  unit/test_validity_mask.cpp
  unit/test_planar.cpp
  unit/test_ply.cpp
  unit/test_error_metric.cpp
  unit/test_serve.cpp
  unit/test_stream.cpp
  unit/test_sphere_lattice.cpp
  unit/test_lod_file.cpp
  unit/test_draco_io.cpp
  unit/test_mesh_formats.cpp
  unit/test_indexed_heap.cpp
)
# lodglobe_http, not lodglobe_serve: the unit tests need no sockets, hence no Beast (server/CMakeLists.txt).
# zlib: the glb tests inflate the texture's PNG and check its chunks' CRCs.
# draco: the no-data test decodes the glb and drc outputs with Draco itself.
target_link_libraries(lodglobe_unit_tests PRIVATE lodglobe_http lodglobe_codec Catch2::Catch2 ZLIB::ZLIB draco::draco lodglobe_warnings)
# -w NoTests: a ctest entry whose filter matches no test case fails instead of passing empty (a
# test name with ';' is split by CMake's lists into a name that matches nothing).
catch_discover_tests(lodglobe_unit_tests EXTRA_ARGS -w NoTests PROPERTIES TIMEOUT 600)
if(LODGLOBE_UNIT_TESTS_ONLY)
  return()
endif()

# The command line end to end on the real ETOPO data.
add_test(NAME cli_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/cli_test.sh $<TARGET_FILE:lodglobe>)
set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 600)

# glb output against the Khronos glTF validator (npm gltf-validator, pinned in tools/package-lock.json,
# installed by deploy/install-npm.sh). Always registered: without node the test fails and says why.
add_executable(write_gltf_samples tools/write_gltf_samples.cpp)
target_link_libraries(write_gltf_samples PRIVATE lodglobe_codec lodglobe_warnings)
add_test(NAME gltf_validator COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/validate_gltf.sh $<TARGET_FILE:write_gltf_samples>)
set_tests_properties(gltf_validator PROPERTIES TIMEOUT 600)
# libFuzzer targets (clang-14, ASan + UBSan) on the .lod container, the stream decoder and the GTX reader, for a
# bounded time; tests/fuzz/run.sh builds them itself because the main build uses GCC. Seconds per
# target: 60, or LODGLOBE_FUZZ_SECONDS from the environment (run.sh reads it, so that the time can
# change without re-running cmake).
add_test(NAME fuzz_lod
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run.sh ${CMAKE_BINARY_DIR} $<TARGET_FILE:lodglobe>
          $<TARGET_FILE:refine_probe> 60)
set_tests_properties(fuzz_lod PROPERTIES TIMEOUT 900)

if(LODGLOBE_BENCH)
  add_subdirectory(bench)
endif()

# `lodglobe serve` over real sockets: curl for HTTP, serve_client (Beast) for the WebSocket stream.
find_package(Boost 1.74 REQUIRED)
add_executable(serve_client integration/serve_client.cpp)
target_link_libraries(serve_client PRIVATE lodglobe_codec Boost::headers lodglobe_warnings)
add_test(NAME serve_end_to_end COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/serve_test.sh
         $<TARGET_FILE:lodglobe> $<TARGET_FILE:serve_client>)
set_tests_properties(serve_end_to_end PROPERTIES TIMEOUT 300)
# Slow WebSocket readers: memory per stalled session stays under the bound, backpressure engages, a
# normal client is served meanwhile, each slow reader gets the whole stream in the end.
add_test(NAME serve_slow_readers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/integration/serve_slow_test.sh
         $<TARGET_FILE:lodglobe> $<TARGET_FILE:serve_client>)
set_tests_properties(serve_slow_readers PROPERTIES TIMEOUT 600)
