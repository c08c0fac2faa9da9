# Assembles the browser client (cmake -P): SRC (web/src), NPM (web/node_modules), WASM_DIR
# (refiner.mjs + refiner.wasm), NODE → DIST. Rebuilt whole: a few hundred kB of copies and one
# esbuild run (~0.3 s).
file(REMOVE_RECURSE ${DIST})
file(COPY ${SRC}/ DESTINATION ${DIST})
file(COPY ${WASM_DIR}/refiner.mjs ${WASM_DIR}/refiner.wasm DESTINATION ${DIST})
# The view, with three.js, as one minified module: three's own build is 2.1 MB of unminified
# script that the page compiled on its critical path; the parts the view uses come to ~0.55 MB.
# The view's sources are replaced by the bundle (colormaps.js stays: the legend imports it too).
file(REMOVE ${DIST}/view/globe_view.js ${DIST}/view/surface_material.js ${DIST}/view/camera_controls.js)
execute_process(
  COMMAND ${NODE} ${NPM}/esbuild/bin/esbuild ${SRC}/view/globe_view.js --bundle --format=esm --minify
          --target=es2022 --legal-comments=eof --log-level=warning --outfile=${DIST}/view/globe_view.js
  RESULT_VARIABLE _esbuild)
if(NOT _esbuild EQUAL 0)
  message(FATAL_ERROR "web client: esbuild could not bundle ${SRC}/view/globe_view.js (exit ${_esbuild})")
endif()
file(COPY ${NPM}/three/LICENSE DESTINATION ${DIST}/vendor/three)
# draco3d ships its decoder as a UMD script that runs in node, browsers and workers; a module
# worker can only import ES modules, so the same code gets an ES export appended.
file(READ ${NPM}/draco3d/draco_decoder_nodejs.js _draco)
file(WRITE ${DIST}/vendor/draco/draco_decoder.mjs "${_draco}\nexport default DracoDecoderModule;\n")
file(COPY ${NPM}/draco3d/draco_decoder.wasm DESTINATION ${DIST}/vendor/draco)
file(WRITE ${DIST}/.built "")
