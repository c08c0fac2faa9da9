// Loads an emscripten module (its JS glue, an ES module, and its .wasm) with both downloads at
// once: the .wasm is fetched and compiled (WebAssembly.compileStreaming, on V8's background
// threads) while the glue script is still arriving, instead of after the glue has run and asked
// for it. The glue's instantiateWasm hook then instantiates the compiled module.
// importGlue: () => import(...) of the glue (a literal path, which the client build leaves
// outside the worker's bundle); wasmUrl: the .wasm's URL; options: the rest of the module's
// settings (locateFile and the like).
export async function loadEmscripten(importGlue, wasmUrl, options = {}) {
  const compiled = WebAssembly.compileStreaming(fetch(wasmUrl));
  compiled.catch(() => {});  // reported below
  let fail;
  // A failed compile or instantiation never calls the glue back, so its promise would wait forever.
  const failed = new Promise((_, reject) => { fail = reject; });
  const { default: createModule } = await importGlue();
  const module = createModule({
    ...options,
    instantiateWasm(imports, receive) {
      compiled.then((m) => WebAssembly.instantiate(m, imports).then((instance) => receive(instance, m)))
        .catch((e) => fail(new Error(`${wasmUrl}: ${e.message}`)));
      return {};  // the exports arrive through receive()
    },
  });
  return Promise.race([module, failed]);
}
