# Benchmarks (run by `make bench` through run-all.sh; not part of ctest: they take minutes).
#   bench_rd     the paper's Figure 7: relative L2 error against vertex count, L2 method vs sub-sampling
#   bench_build  hierarchy build time, removals/s and peak RSS, with OpenMesh's quadric decimater beside
#   bench_size   stream size per record part against Draco single-rate; decoder records/s
#   bench_mesh_steps  a cold /mesh request's steps (restore, records, mesh copy, glb/drc/ply), timed
#   bench_decode the native decoder's records/s on one thread and on two (the synthesis pipeline)
add_executable(bench_rd bench_rd.cpp)
target_link_libraries(bench_rd PRIVATE lodglobe_codec lodglobe_warnings)

add_executable(bench_build bench_build.cpp)
target_link_libraries(bench_build PRIVATE lodglobe_codec OpenMeshTools lodglobe_warnings)

# bench_size: stream size against Draco single-rate, raw and zstd; the decoder's speed.
find_package(zstd REQUIRED)
add_executable(bench_size bench_size.cpp)
target_link_libraries(bench_size PRIVATE lodglobe_codec zstd::libzstd_shared lodglobe_warnings)

add_executable(bench_mesh_steps bench_mesh_steps.cpp)
target_link_libraries(bench_mesh_steps PRIVATE lodglobe_codec lodglobe_warnings)

add_executable(bench_decode bench_decode.cpp)
target_link_libraries(bench_decode PRIVATE lodglobe_codec lodglobe_warnings)

# bench_serve: `lodglobe serve` under concurrent WebSocket and HTTP load, nginx beside it.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
add_executable(bench_serve bench_serve.cpp)
target_link_libraries(bench_serve PRIVATE lodglobe_core Boost::headers Threads::Threads lodglobe_warnings)
