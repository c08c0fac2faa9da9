# The browser's refiner: codec/'s lodglobe_core compiled to WebAssembly with Debian's emscripten
# (an ES module), plus a native probe through the same C ABI so that a test can compare the two.
add_executable(refine_probe wasm/refine_probe.cpp wasm/refiner_api.cpp)
target_link_libraries(refine_probe PRIVATE lodglobe_codec lodglobe_warnings)

find_program(LODGLOBE_EMXX em++)
find_program(LODGLOBE_NODE node)
if(LODGLOBE_EMXX AND LODGLOBE_NODE)
  # Headers only from Eigen and nlohmann-json: expose just those two directories to em++ (adding
  # /usr/include would pull the host's libc headers into the wasm build).
  set(_inc ${CMAKE_CURRENT_BINARY_DIR}/wasm-include)
  file(MAKE_DIRECTORY ${_inc})
  file(CREATE_LINK /usr/include/nlohmann ${_inc}/nlohmann SYMBOLIC)
  get_target_property(_core_sources lodglobe_core SOURCES)
  list(TRANSFORM _core_sources PREPEND ${PROJECT_SOURCE_DIR}/codec/)
  set(_wasm_sources ${_core_sources} ${CMAKE_CURRENT_SOURCE_DIR}/wasm/refiner_api.cpp)
  # One em++ command compiles every source, so it has no per-file depfile: it depends on every
  # header it can include as well (a header-only change, e.g. stencil.hpp, left a stale wasm).
  file(GLOB _wasm_headers CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/codec/include/lodglobe/*.hpp ${PROJECT_SOURCE_DIR}/codec/src/*.hpp)
  set(_exports "['_lg_open','_lg_init','_lg_set_base','_lg_begin_chunk','_lg_step','_lg_in_chunk','_lg_error','_lg_full_vertices','_lg_base_vertices','_lg_vertices','_lg_complete','_lg_refine_to','_lg_snapshot','_lg_values','_lg_positions','_lg_triangle_count','_lg_triangles','_lg_sync','_lg_mirror_vertices','_lg_mirror_values','_lg_mirror_positions','_lg_mirror_faces','_lg_value_runs','_lg_value_run_count','_lg_face_runs','_lg_face_run_count','_lg_raycast','_lg_raycast_result','_lg_set_export','_lg_exported','_lg_exported_size','_lg_clear_exported','_lg_apply_records','_lg_applied_bytes','_malloc','_free']")
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs ${CMAKE_CURRENT_BINARY_DIR}/refiner.wasm
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs
            ${LODGLOBE_EMXX} -std=c++20 -O3 -fwasm-exceptions -DNDEBUG -DEIGEN_DONT_VECTORIZE
            -I${PROJECT_SOURCE_DIR}/codec/include -I/usr/include/eigen3 -I${_inc}
            ${_wasm_sources}
            -sMODULARIZE=1 -sEXPORT_ES6=1 -sENVIRONMENT=web,worker -sALLOW_MEMORY_GROWTH=1
            -sEXPORTED_FUNCTIONS=${_exports} -sEXPORTED_RUNTIME_METHODS=['UTF8ToString','stringToUTF8','lengthBytesUTF8','HEAPU8','HEAPF64','HEAPF32','HEAP32','HEAPU32']
            -o ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs
    DEPENDS ${_wasm_sources} ${_wasm_headers}
    COMMENT "em++: lodglobe_core -> refiner.wasm"
    VERBATIM)
  add_custom_target(refiner_wasm ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs)
  add_test(NAME wasm_refiner_matches_native
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/wasm/compare_wasm.sh $<TARGET_FILE:lodglobe> $<TARGET_FILE:refine_probe>
            ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs ${CMAKE_CURRENT_BINARY_DIR}/refiner.wasm)
  set_tests_properties(wasm_refiner_matches_native PROPERTIES TIMEOUT 600)
else()
  message(WARNING "em++ or node not found: the WebAssembly refiner and its test are skipped (run deploy/install-deps.sh)")
endif()

# The browser client: web/src plus the pieces it loads from npm packages (draco3d's decoder) and
# the wasm refiner, copied into build/web/dist, which `lodglobe serve --web` serves as is; the view
# (view/globe_view.js and what it imports, three.js included) is one module bundled and minified
# by esbuild (web/README.md says why). The npm packages are installed by deploy/install-npm.sh
# (make deps); without them the client and its tests are skipped.
set(LODGLOBE_WEB_DIST ${CMAKE_CURRENT_BINARY_DIR}/dist)
set(_npm ${CMAKE_CURRENT_SOURCE_DIR}/node_modules)
if(TARGET refiner_wasm AND EXISTS ${_npm}/three/package.json AND EXISTS ${_npm}/draco3d/package.json
   AND EXISTS ${_npm}/esbuild/package.json)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_npm}/.package-lock.json)
  file(GLOB_RECURSE _client_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*)
  add_custom_command(
    OUTPUT ${LODGLOBE_WEB_DIST}/.built
    COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/src -DNPM=${_npm} -DWASM_DIR=${CMAKE_CURRENT_BINARY_DIR}
            -DDIST=${LODGLOBE_WEB_DIST} -DNODE=${LODGLOBE_NODE} -P ${CMAKE_CURRENT_SOURCE_DIR}/build_client.cmake
    DEPENDS ${_client_sources} ${CMAKE_CURRENT_SOURCE_DIR}/build_client.cmake ${_npm}/.package-lock.json
            ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs ${CMAKE_CURRENT_BINARY_DIR}/refiner.wasm
    COMMENT "web client -> ${LODGLOBE_WEB_DIST}"
    VERBATIM)
  add_custom_target(web_client ALL DEPENDS ${LODGLOBE_WEB_DIST}/.built)
  # The colour maps' ramp texture against the legend's gradient (plain node, no browser).
  add_test(NAME web_colormaps COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_colormaps.mjs)
  add_test(NAME web_colour_range COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_colour_range.mjs)
  add_test(NAME web_relief_range COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_relief_range.mjs)
  # The no-data rule of the page and the shader against hand-worked cases (plain node).
  add_test(NAME web_no_data COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_no_data.mjs)
  # The page's count formatter against Intl.NumberFormat (plain node).
  add_test(NAME web_format COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_format.mjs)
  # The panel's target box: counts, errors, typos (plain node).
  add_test(NAME web_target_input COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_target_input.mjs)
  # When the view draws stream data: throttle, the last update, the hold before a finish (plain node).
  add_test(NAME web_draw_schedule COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/unit/web_draw_schedule.mjs)

  find_program(LODGLOBE_CHROMIUM chromium PATHS /usr/bin)
  if(LODGLOBE_CHROMIUM AND EXISTS ${_npm}/playwright-core/package.json)
    # End to end: a real `lodglobe serve` and headless Chromium (tests/e2e/web_e2e.mjs).
    add_test(NAME web_e2e
      COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/e2e/web_e2e.mjs
              --lodglobe $<TARGET_FILE:lodglobe> --web ${LODGLOBE_WEB_DIST} --chromium ${LODGLOBE_CHROMIUM}
              --out ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(web_e2e PROPERTIES TIMEOUT 400 RUN_SERIAL TRUE)
    # `cmake --build build --target bench_web` (also in tests/bench/run-all.sh): ETOPO5 level 8 in
    # the browser; LODGLOBE_BENCH_WEB_LEVEL=6 for a quick run.
    set(LODGLOBE_BENCH_WEB_LEVEL 8 CACHE STRING "icosphere level of bench_web's ETOPO5 data set")
    add_custom_target(bench_web
      COMMAND ${LODGLOBE_NODE} ${PROJECT_SOURCE_DIR}/tests/bench/bench_web.mjs --lodglobe $<TARGET_FILE:lodglobe>
              --web ${LODGLOBE_WEB_DIST} --chromium ${LODGLOBE_CHROMIUM} --out ${PROJECT_BINARY_DIR}/bench
              --level ${LODGLOBE_BENCH_WEB_LEVEL}
      DEPENDS web_client lodglobe
      USES_TERMINAL VERBATIM)
  else()
    message(WARNING "chromium or playwright-core missing: the web end-to-end test is skipped (make deps)")
  endif()
else()
  message(WARNING "web/node_modules missing: the browser client is not built (deploy/install-npm.sh)")
endif()
