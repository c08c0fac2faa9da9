# Assembles the browser client (cmake -P): SRC (web/src), NPM (web/node_modules), WASM_DIR
# (refiner.mjs + refiner.wasm) → DIST. Rebuilt whole: a few hundred kB of copies.
file(REMOVE_RECURSE ${DIST})
file(COPY ${SRC}/ DESTINATION ${DIST})
file(COPY ${WASM_DIR}/refiner.mjs ${WASM_DIR}/refiner.wasm DESTINATION ${DIST})
# three's ES module (three.module.js imports ./three.core.js) and its licence.
file(COPY ${NPM}/three/build/three.module.js ${NPM}/three/build/three.core.js ${NPM}/three/LICENSE
     DESTINATION ${DIST}/vendor/three)
# draco3d ships its decoder as a UMD script that runs in node, browsers and workers; a module
# worker can only import ES modules, so the same code gets an ES export appended.
file(READ ${NPM}/draco3d/draco_decoder_nodejs.js _draco)
file(WRITE ${DIST}/vendor/draco/draco_decoder.mjs "${_draco}\nexport default DracoDecoderModule;\n")
file(COPY ${NPM}/draco3d/draco_decoder.wasm DESTINATION ${DIST}/vendor/draco)
file(WRITE ${DIST}/.built "")
