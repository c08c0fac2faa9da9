# lodglobe_core: the mathematics and the refiner — Eigen and the standard library only, so the
# same sources compile to WebAssembly for the browser.
add_library(lodglobe_core STATIC
  src/local_analysis.cpp
  src/refiner.cpp
  src/hierarchy.cpp
  src/position_grid.cpp
  src/stream.cpp
  src/lod_file.cpp
  src/icosphere.cpp
  src/sphere_lattice.cpp
  src/lattice_locator.cpp
  src/synthesis_pipeline.cpp
)
target_include_directories(lodglobe_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Threads: StreamDecoder's synthesis pipeline (native builds).
find_package(Threads REQUIRED)
target_link_libraries(lodglobe_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads PRIVATE lodglobe_warnings)
# Scalar Eigen kernels everywhere: SIMD reductions sum in another order than the WebAssembly build
# (which has no SIMD), and the browser must reproduce the server's values to the last bits.
target_compile_definitions(lodglobe_core PUBLIC EIGEN_DONT_VECTORIZE)

# lodglobe_codec: inputs, exact predicates, the hierarchy builder and the file format.
add_library(lodglobe_codec STATIC
  src/predicates.cpp
  src/retriangulate.cpp
  src/builder.cpp
  src/mesh_check.cpp
  src/error_metric.cpp
  src/grid.cpp
  src/grid_gtx.cpp
  src/grid_netcdf.cpp
  src/read_grid.cpp
  src/planar_random.cpp
  src/ply.cpp
  src/draco_io.cpp
  src/lod_writer.cpp
  src/lod_dataset.cpp
  src/validity_mask.cpp
  src/mesh_formats.cpp
  src/gltf.cpp
)
target_link_libraries(lodglobe_codec PUBLIC lodglobe_core OpenMeshCore netCDF::netcdf
  nlohmann_json::nlohmann_json PRIVATE CGAL::CGAL draco::draco ZLIB::ZLIB lodglobe_warnings)
# OpenMesh's headers trip -Wpedantic / -Wshadow; keep our warnings on our code.
get_target_property(_om_inc OpenMeshCore INTERFACE_INCLUDE_DIRECTORIES)
if(_om_inc)
  target_include_directories(lodglobe_codec SYSTEM PUBLIC ${_om_inc})
endif()
target_compile_definitions(lodglobe_codec PUBLIC _USE_MATH_DEFINES)
