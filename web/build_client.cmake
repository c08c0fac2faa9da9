# Assembles the browser client (cmake -P): SRC (web/src), NPM (web/node_modules), WASM_DIR
# (refiner.mjs + refiner.wasm), NODE → DIST. Rebuilt whole: a few hundred kB of copies and three
# esbuild runs (~1 s).
file(REMOVE_RECURSE ${DIST})
# What the page loads as it is; every other source is inside one of the bundles below.
file(COPY ${SRC}/index.html ${SRC}/boot.js ${SRC}/style.css DESTINATION ${DIST})
file(COPY ${WASM_DIR}/refiner.mjs ${WASM_DIR}/refiner.wasm DESTINATION ${DIST})
# Four minified modules, each with everything it imports (the fourth, the reading worker of a
# two-worker decode, is the stream worker's refiner wrapper and nothing else):
# - the view, with three.js: three's own build is 2.1 MB of unminified script that the page
#   compiled on its critical path; the parts the view uses come to ~0.55 MB;
# - the page and the worker: main.js imported six modules in two rounds and the worker seven in
#   three, and in headless Chromium on 2 cores each round cost ~50-80 ms before the first line ran
#   (bundled: the base drawn 665 ms after navigation instead of 756, median of 10 loads each,
#   alternating).
# What each loads at run time stays apart: the view (imported when the page starts, preloaded by
# index.html), the wasm refiner's and Draco's emscripten modules (they find their .wasm files next
# to themselves).
foreach(_entry "view/globe_view.js"
               "main.js|--external:./view/globe_view.js"
               "worker/stream_worker.js|--external:../refiner.mjs|--external:../vendor/draco/draco_decoder.mjs"
               "worker/reader_worker.js|--external:../refiner.mjs")
  string(REPLACE "|" ";" _externals "${_entry}")
  list(POP_FRONT _externals _module)
  execute_process(
    COMMAND ${NODE} ${NPM}/esbuild/bin/esbuild ${SRC}/${_module} --bundle --format=esm --minify --target=es2022
            --legal-comments=eof --log-level=warning ${_externals} --outfile=${DIST}/${_module}
    RESULT_VARIABLE _esbuild)
  if(NOT _esbuild EQUAL 0)
    message(FATAL_ERROR "web client: esbuild could not bundle ${SRC}/${_module} (exit ${_esbuild})")
  endif()
endforeach()
file(COPY ${NPM}/three/LICENSE DESTINATION ${DIST}/vendor/three)
# draco3d ships its decoder as a UMD script that runs in node, browsers and workers; a module
# worker can only import ES modules, so the same code gets an ES export appended.
file(READ ${NPM}/draco3d/draco_decoder_nodejs.js _draco)
file(WRITE ${DIST}/vendor/draco/draco_decoder.mjs "${_draco}\nexport default DracoDecoderModule;\n")
file(COPY ${NPM}/draco3d/draco_decoder.wasm DESTINATION ${DIST}/vendor/draco)
file(WRITE ${DIST}/.built "")
