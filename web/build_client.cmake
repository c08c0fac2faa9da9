# Assembles the browser client (cmake -P): SRC (web/src), NPM (web/node_modules), WASM_DIR
# (refiner.mjs + refiner.wasm), NODE → DIST. Rebuilt whole: a few hundred kB of copies and three
# esbuild runs (~1 s).
file(REMOVE_RECURSE ${DIST})
file(COPY ${SRC}/ DESTINATION ${DIST})
file(COPY ${WASM_DIR}/refiner.mjs ${WASM_DIR}/refiner.wasm DESTINATION ${DIST})
# The view, with three.js, as one minified module: three's own build is 2.1 MB of unminified
# script that the page compiled on its critical path; the parts the view uses come to ~0.55 MB.
# The view's sources are replaced by the bundle.
file(REMOVE ${DIST}/view/globe_view.js ${DIST}/view/surface_material.js ${DIST}/view/camera_controls.js)
execute_process(
  COMMAND ${NODE} ${NPM}/esbuild/bin/esbuild ${SRC}/view/globe_view.js --bundle --format=esm --minify
          --target=es2022 --legal-comments=eof --log-level=warning --outfile=${DIST}/view/globe_view.js
  RESULT_VARIABLE _esbuild)
if(NOT _esbuild EQUAL 0)
  message(FATAL_ERROR "web client: esbuild could not bundle ${SRC}/view/globe_view.js (exit ${_esbuild})")
endif()
# The page's own modules and the worker's, each one minified module too: main.js imported six
# modules in two rounds and the worker seven in three, and in headless Chromium on 2 cores each
# round cost ~50-80 ms before the first line ran (bundled: the base drawn 665 ms after navigation
# instead of 756, median of 10 loads each, alternating). What each loads at run time stays apart:
# the view (imported when the page starts, preloaded by index.html), the wasm refiner's and
# Draco's emscripten modules (they find their .wasm files next to themselves).
foreach(_entry "main.js|main.js|--external:./view/globe_view.js"
               "worker/stream_worker.js|worker/stream_worker.js|--external:../refiner.mjs|--external:../vendor/draco/draco_decoder.mjs")
  string(REPLACE "|" ";" _parts "${_entry}")
  list(POP_FRONT _parts _in _out)
  execute_process(
    COMMAND ${NODE} ${NPM}/esbuild/bin/esbuild ${SRC}/${_in} --bundle --format=esm --minify --target=es2022
            --legal-comments=eof --log-level=warning ${_parts} --outfile=${DIST}/${_out}
    RESULT_VARIABLE _esbuild)
  if(NOT _esbuild EQUAL 0)
    message(FATAL_ERROR "web client: esbuild could not bundle ${SRC}/${_in} (exit ${_esbuild})")
  endif()
endforeach()
# What the bundles hold is not loaded on its own any more.
file(REMOVE ${DIST}/view/colormaps.js ${DIST}/api.js ${DIST}/url_state.js ${DIST}/stream_client.js ${DIST}/error_curve.js
     ${DIST}/worker/refiner_module.js ${DIST}/worker/draco_base.js ${DIST}/worker/stream_connection.js
     ${DIST}/worker/update_runs.js ${DIST}/worker/wasm_loader.js)
file(REMOVE_RECURSE ${DIST}/ui)
file(COPY ${NPM}/three/LICENSE DESTINATION ${DIST}/vendor/three)
# draco3d ships its decoder as a UMD script that runs in node, browsers and workers; a module
# worker can only import ES modules, so the same code gets an ES export appended.
file(READ ${NPM}/draco3d/draco_decoder_nodejs.js _draco)
file(WRITE ${DIST}/vendor/draco/draco_decoder.mjs "${_draco}\nexport default DracoDecoderModule;\n")
file(COPY ${NPM}/draco3d/draco_decoder.wasm DESTINATION ${DIST}/vendor/draco)
file(WRITE ${DIST}/.built "")
