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
  set(_exports "['_lg_open','_lg_init','_lg_set_base','_lg_begin_chunk','_lg_step','_lg_in_chunk','_lg_error','_lg_full_vertices','_lg_base_vertices','_lg_vertices','_lg_complete','_lg_refine_to','_lg_snapshot','_lg_values','_lg_positions','_lg_triangle_count','_lg_triangles','_malloc','_free']")
  add_custom_command(
    OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs ${CMAKE_CURRENT_BINARY_DIR}/refiner.wasm
    COMMAND ${CMAKE_COMMAND} -E env NODE_PATH=/usr/share/nodejs
            ${LODGLOBE_EMXX} -std=c++20 -O2 -fexceptions -DNDEBUG -DEIGEN_DONT_VECTORIZE
            -I${PROJECT_SOURCE_DIR}/codec/include -I/usr/include/eigen3 -I${_inc}
            ${_wasm_sources}
            -sMODULARIZE=1 -sEXPORT_ES6=1 -sENVIRONMENT=web -sALLOW_MEMORY_GROWTH=1
            -sEXPORTED_FUNCTIONS=${_exports} -sEXPORTED_RUNTIME_METHODS=['UTF8ToString','stringToUTF8','lengthBytesUTF8','HEAPU8','HEAPF64','HEAP32','HEAPU32']
            -o ${CMAKE_CURRENT_BINARY_DIR}/refiner.mjs
    DEPENDS ${_wasm_sources}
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
