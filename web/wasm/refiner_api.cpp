// The refiner behind a C ABI: the same codec/ sources, compiled natively (for the comparison
// probe) and to WebAssembly with emscripten (for the browser and the node test). A handle-free
// API: one hierarchy at a time per module instance, which is what a Web Worker holds.
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>

#include "lodglobe/hierarchy_file.hpp"
#include "lodglobe/refiner.hpp"

namespace {
struct State {
  lodglobe::HierarchyFile file;
  std::unique_ptr<lodglobe::Refiner> refiner;
  std::string error;
  std::vector<double> values;
};
State g;

void reset_refiner() { g.refiner = std::make_unique<lodglobe::Refiner>(lodglobe::base_refiner(g.file.hierarchy)); }
}  // namespace

extern "C" {

// Loads a .lod from memory; 0 on success, otherwise lg_error() says why.
int lg_open(const char* bytes, size_t size) {
  try {
    g.file = lodglobe::parse_hierarchy_file("hierarchy", std::vector<char>(bytes, bytes + size));
    reset_refiner();
    g.error.clear();
    return 0;
  } catch (const std::exception& e) {
    g.error = e.what();
    g.refiner.reset();
    return 1;
  }
}

const char* lg_error() { return g.error.c_str(); }
size_t lg_full_vertices() { return g.refiner ? g.file.hierarchy.n() : 0; }
size_t lg_base_vertices() { return g.refiner ? g.file.hierarchy.m() : 0; }
size_t lg_vertices() { return g.refiner ? g.refiner->vertex_count() : 0; }

// Refines (forward only; going back restarts from the base) until `vertices` are present.
int lg_refine_to(size_t vertices) {
  if (!g.refiner) return 1;
  const lodglobe::Hierarchy& h = g.file.hierarchy;
  if (vertices < h.m() || vertices > h.n()) {
    g.error = "vertex count out of range";
    return 1;
  }
  try {
    if (vertices < g.refiner->vertex_count()) reset_refiner();
    lodglobe::refine_forward(*g.refiner, h, vertices);
    return 0;
  } catch (const std::exception& e) {
    g.error = e.what();
    return 1;
  }
}

// Values of every vertex id (0 for those not present), n doubles.
const double* lg_values() {
  if (!g.refiner) return nullptr;
  const size_t n = g.file.hierarchy.n();
  g.values.assign(n, 0.0);
  for (uint32_t v = 0; v < n; ++v)
    if (g.refiner->alive(v)) g.values[v] = g.refiner->value(v);
  return g.values.data();
}

}  // extern "C"
