# The `lodglobe` executable: one subcommand per job (build, extract, info, serve).
find_package(Boost 1.74 REQUIRED)  # header-only parts: Asio and Beast
find_package(Threads REQUIRED)

# The server as libraries, so that tests link the same code. lodglobe_http: everything but the
# sockets (router, cache, catalog, stream protocol...), what the unit tests link. lodglobe_serve adds
# net.cpp, the only translation unit that includes Beast: each one costs ~20 s to compile here (much
# more under sanitizers), and no unit test needs it, so the sanitizer build of the unit tests skips it.
add_library(lodglobe_http STATIC
  http/log.cpp
  http/metrics.cpp
  http/mesh_cache.cpp
  http/static_files.cpp
  http/catalog.cpp
  http/keyframes.cpp
  http/mesh_encode.cpp
  http/gzip.cpp
  http/router.cpp
  http/stream_protocol.cpp
)
target_include_directories(lodglobe_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/http)
target_link_libraries(lodglobe_http PUBLIC lodglobe_codec PRIVATE ZLIB::ZLIB Threads::Threads lodglobe_warnings)

add_library(lodglobe_serve STATIC http/net.cpp)
target_link_libraries(lodglobe_serve PUBLIC lodglobe_http PRIVATE Boost::headers Threads::Threads lodglobe_warnings)
target_compile_definitions(lodglobe_serve PRIVATE LODGLOBE_VERSION="${PROJECT_VERSION}")

add_executable(lodglobe
  main.cpp
  cmd_build.cpp
  cmd_extract.cpp
  cmd_serve.cpp
)
target_link_libraries(lodglobe PRIVATE lodglobe_serve lodglobe_codec CLI11::CLI11 lodglobe_warnings)
target_compile_definitions(lodglobe PRIVATE LODGLOBE_VERSION="${PROJECT_VERSION}")
