# The `lodglobe` executable: one subcommand per job (build, extract, info; serve comes with the
# server). Boost.Beast will live in its own few translation units here.
add_executable(lodglobe
  main.cpp
  cmd_build.cpp
  cmd_extract.cpp
)
target_link_libraries(lodglobe PRIVATE lodglobe_codec CLI11::CLI11 lodglobe_warnings)
target_compile_definitions(lodglobe PRIVATE LODGLOBE_VERSION="${PROJECT_VERSION}")
