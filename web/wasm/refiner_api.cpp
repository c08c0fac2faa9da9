// The stream decoder behind a C ABI: the same codec/ sources, compiled natively (for the comparison
// probe) and to WebAssembly with emscripten (for the browser's Web Worker and the node test). One
// stream per module instance, which is what a worker holds.
//
// Streaming use (the browser): lg_init(stream parameters from the server's hello), lg_set_base (the
// base mesh as a Draco decoder returned it), then lg_begin_chunk + lg_step for each chunk received.
// File use (tests): lg_open(a whole .lod) + lg_set_base, then lg_refine_to(N).
#include <cstdint>
#include <cstring>
#include <memory>
#include <optional>
#include <string>

#include "lodglobe/lod_file.hpp"
#include "lodglobe/stream.hpp"

namespace {
struct State {
  std::optional<lodglobe::LodFile> file;
  std::unique_ptr<lodglobe::StreamDecoder> decoder;
  std::vector<uint8_t> chunk;  // the chunk being decoded (the decoder reads it in place)
  std::string error;
  lodglobe::ScalarMesh mesh;  // the last snapshot handed out
};
State g;

template <class F>
int guarded(F f) {
  try {
    f();
    g.error.clear();
    return 0;
  } catch (const std::exception& e) {
    g.error = e.what();
    return 1;
  }
}

void need_decoder() {
  if (!g.decoder) throw std::runtime_error("no stream: call lg_init or lg_open first");
}
}  // namespace

extern "C" {

const char* lg_error() { return g.error.c_str(); }

// The stream parameters (the "stream" object of the metadata) as JSON text.
int lg_init(const char* params_json) {
  return guarded([&] {
    g.file.reset();
    g.decoder = std::make_unique<lodglobe::StreamDecoder>(
        lodglobe::StreamParams::from_json(nlohmann::json::parse(params_json)));
  });
}

// A whole .lod in memory: validates the container and keeps its chunks for lg_refine_to.
int lg_open(const uint8_t* bytes, size_t size) {
  return guarded([&] {
    g.decoder.reset();
    g.file = lodglobe::LodFile::from_bytes("stream", std::vector<uint8_t>(bytes, bytes + size));
    g.decoder = std::make_unique<lodglobe::StreamDecoder>(lodglobe::StreamParams::from_json(g.file->metadata().at("stream")));
  });
}

// The base mesh: m positions (x, y, z doubles), m integer values, t triangles (3 indices each).
int lg_set_base(const double* positions, const int32_t* values, size_t m, const uint32_t* triangles, size_t t) {
  return guarded([&] {
    need_decoder();
    std::vector<lodglobe::Vec3> p(m);
    for (size_t i = 0; i < m; ++i) p[i] = {positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]};
    std::vector<lodglobe::Triangle> tri(t);
    for (size_t i = 0; i < t; ++i) tri[i] = {triangles[3 * i], triangles[3 * i + 1], triangles[3 * i + 2]};
    g.decoder->set_base(p, std::span<const int32_t>(values, m), tri);
  });
}

// Starts decoding chunk `index` (the bytes are copied).
int lg_begin_chunk(size_t index, const uint8_t* bytes, size_t size) {
  return guarded([&] {
    need_decoder();
    if (g.decoder->in_chunk()) throw std::runtime_error("the previous chunk is not finished");
    g.chunk.assign(bytes, bytes + size);
    g.decoder->begin_chunk(index, g.chunk);
  });
}

// Applies up to `max_records` records of the current chunk; returns how many, or -1 (lg_error).
long lg_step(size_t max_records) {
  long applied = -1;
  guarded([&] {
    need_decoder();
    applied = long(g.decoder->step(max_records));
  });
  return applied;
}

int lg_in_chunk() { return g.decoder && g.decoder->in_chunk() ? 1 : 0; }

// File use: refine (forward only) until `vertices` are present.
int lg_refine_to(size_t vertices) {
  return guarded([&] {
    need_decoder();
    if (!g.file) throw std::runtime_error("lg_refine_to needs a file opened with lg_open");
    g.decoder->refine_to(vertices, [](size_t i) { return g.file->chunk_bytes(i); });
  });
}

size_t lg_full_vertices() { return g.decoder ? size_t(g.decoder->params().n) : 0; }
size_t lg_base_vertices() { return g.decoder ? size_t(g.decoder->params().m) : 0; }
size_t lg_vertices() { return g.decoder ? size_t(g.decoder->vertex_count()) : 0; }
int lg_complete() { return g.decoder && g.decoder->complete() ? 1 : 0; }

// A snapshot of the current mesh (valid until the next lg_snapshot): lg_vertices() values and
// positions, lg_triangle_count() triangles; vertex i is stream vertex i.
size_t lg_snapshot() {
  if (!g.decoder) return 0;
  g.mesh = g.decoder->mesh();
  return g.mesh.vertex_count();
}
const double* lg_values() { return g.mesh.values.data(); }
const double* lg_positions() { return g.mesh.positions.empty() ? nullptr : g.mesh.positions[0].data(); }
size_t lg_triangle_count() { return g.mesh.triangles.size(); }
const uint32_t* lg_triangles() { return g.mesh.triangles.empty() ? nullptr : g.mesh.triangles[0].data(); }

}  // extern "C"
