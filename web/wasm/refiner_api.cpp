// The stream decoder behind a C ABI: the same codec/ sources, compiled natively (for the comparison
// probe) and to WebAssembly with emscripten (for the browser's Web Worker and the node test). One
// stream per module instance, which is what a worker holds.
//
// Streaming use (the browser): lg_init(stream parameters from the server's hello), lg_set_base (the
// base mesh as a Draco decoder returned it), then lg_begin_chunk + lg_step for each chunk received.
// File use (tests): lg_open(a whole .lod) + lg_set_base, then lg_refine_to(N).
#include <cmath>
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
  size_t applied_bytes = 0;   // what the last lg_apply_records took
};
State g;

// What the browser's GPU buffers hold, as float32 (values, positions) and u32 (face slots), and the
// runs of entries that changed at the last lg_sync. A record changes the values of its whole stencil
// (synthesis and drift corrections) and rewrites a few face slots, scattered over the arrays, so
// the browser uploads only these runs instead of whole buffers. Comparing against the mirror (rather
// than tracking record by record) also covers the final-corrections chunk, which changes everything.
struct GpuMirror {
  std::vector<float> values, positions;
  std::vector<uint32_t> faces;  // 3 per slot; a free slot is (0, 0, 0), a degenerate triangle
  size_t vertices = 0, slots = 0;
  std::vector<uint32_t> value_runs, face_runs;  // (first, count) pairs
};
GpuMirror gm;

// Appends index i to runs, joining it to the last run when the gap is at most `join` entries
// (uploading a few unchanged entries costs less than another bufferSubData call).
void add_to_runs(std::vector<uint32_t>& runs, uint32_t i, uint32_t join) {
  if (!runs.empty()) {
    const uint32_t end = runs[runs.size() - 2] + runs.back();
    if (i < end + join) {
      runs.back() = i + 1 - runs[runs.size() - 2];
      return;
    }
  }
  runs.push_back(i);
  runs.push_back(1);
}

double raycast_out[8];  // t, barycentric b0 b1 b2, vertex ids a b c, value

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
    gm = GpuMirror{};
    g.decoder = std::make_unique<lodglobe::StreamDecoder>(
        lodglobe::StreamParams::from_json(nlohmann::json::parse(params_json)));
  });
}

// A whole .lod in memory: validates the container and keeps its chunks for lg_refine_to.
int lg_open(const uint8_t* bytes, size_t size) {
  return guarded([&] {
    g.decoder.reset();
    gm = GpuMirror{};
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

// Two workers (web/README.md, "Two workers"): the reading one sets export mode, and after each
// lg_step takes the records' bytes (lg_exported, lg_exported_size, then lg_clear_exported); the
// applying one gives them to lg_apply_records, which returns how many records it applied (up to
// max_records; -1 and lg_error on bad bytes) and lg_applied_bytes how many bytes they took.
int lg_set_export(int on) {
  return guarded([&] {
    need_decoder();
    g.decoder->set_export(on != 0);
  });
}
const uint8_t* lg_exported() { return g.decoder ? g.decoder->exported().data() : nullptr; }
size_t lg_exported_size() { return g.decoder ? g.decoder->exported().size() : 0; }
void lg_clear_exported() {
  if (g.decoder) g.decoder->exported().clear();
}
long lg_apply_records(const uint8_t* bytes, size_t size, size_t max_records) {
  long applied = -1;
  g.applied_bytes = 0;
  guarded([&] {
    need_decoder();
    applied = long(g.decoder->apply_records(std::span<const uint8_t>(bytes, size), max_records, &g.applied_bytes));
  });
  return applied;
}
size_t lg_applied_bytes() { return g.applied_bytes; }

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

// Brings the GPU mirror up to the decoder's state and lists what changed (lg_value_runs, lg_face_runs;
// new vertices are lg_mirror_vertices() before the call .. after). Returns the slot count or -1.
long lg_sync() {
  long slots = -1;
  guarded([&] {
    need_decoder();
    const lodglobe::Refiner& r = g.decoder->refiner();
    const size_t nv = r.vertex_count(), ns = r.face_slots();
    // Grows with the vertices present (not sized for n at once: that would hold up the base).
    if (gm.values.size() < nv) {
      gm.values.resize(nv, 0.0f);
      gm.positions.resize(3 * nv, 0.0f);
    }
    gm.value_runs.clear();
    gm.face_runs.clear();
    for (size_t v = gm.vertices; v < nv; ++v)
      for (int c = 0; c < 3; ++c) gm.positions[3 * v + c] = float(r.position(uint32_t(v))[c]);
    for (size_t v = 0; v < nv; ++v) {
      const float x = float(r.value(uint32_t(v)));
      if (x != gm.values[v] || v >= gm.vertices) {
        gm.values[v] = x;
        add_to_runs(gm.value_runs, uint32_t(v), 16);
      }
    }
    gm.vertices = nv;
    if (gm.faces.size() < 3 * ns) gm.faces.resize(3 * ns + 3 * 1024, 0);
    for (size_t f = 0; f < std::max(ns, gm.slots); ++f) {
      lodglobe::Triangle t{0, 0, 0};
      if (f < ns && r.face_alive(uint32_t(f))) t = r.face(uint32_t(f));
      uint32_t* m = &gm.faces[3 * f];
      if (m[0] != t[0] || m[1] != t[1] || m[2] != t[2] || f >= gm.slots) {
        m[0] = t[0], m[1] = t[1], m[2] = t[2];
        add_to_runs(gm.face_runs, uint32_t(f), 16);
      }
    }
    gm.slots = ns;
    slots = long(ns);
  });
  return slots;
}
size_t lg_mirror_vertices() { return gm.vertices; }
const float* lg_mirror_values() { return gm.values.data(); }
const float* lg_mirror_positions() { return gm.positions.data(); }
const uint32_t* lg_mirror_faces() { return gm.faces.data(); }
const uint32_t* lg_value_runs() { return gm.value_runs.data(); }
size_t lg_value_run_count() { return gm.value_runs.size() / 2; }
const uint32_t* lg_face_runs() { return gm.face_runs.data(); }
size_t lg_face_run_count() { return gm.face_runs.size() / 2; }

// The nearest triangle hit by the ray origin + t dir (t > 0), on the surface as drawn: each vertex
// lifted by `lift` x value (sphere: radius 1 + lift x value; plane: z = lift x value), as the vertex
// shader does. Returns the face slot (-1: no hit); lg_raycast_result() gives t, the barycentric
// coordinates, the three vertex ids and the value interpolated from the decoder's doubles.
// Brute force (Moller-Trumbore over every slot): a few ms at a million triangles in wasm, and it
// runs in the worker, so the page does not wait for it.
long lg_raycast(double ox, double oy, double oz, double dx, double dy, double dz, double lift) {
  if (!g.decoder) return -1;
  const lodglobe::Refiner& r = g.decoder->refiner();
  const bool sphere = g.decoder->params().domain == lodglobe::Domain::sphere;
  auto lifted = [&](uint32_t v) {
    lodglobe::Vec3 p = r.position(v);
    const double h = lift * r.value(v);
    if (sphere)
      for (double& c : p) c *= 1 + h;
    else
      p[2] += h;
    return p;
  };
  long best = -1;
  double best_t = INFINITY, bu = 0, bv = 0;
  for (size_t f = 0; f < r.face_slots(); ++f) {
    if (!r.face_alive(uint32_t(f))) continue;
    const lodglobe::Triangle& tr = r.face(uint32_t(f));
    const lodglobe::Vec3 a = lifted(tr[0]), b = lifted(tr[1]), c = lifted(tr[2]);
    const double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double p[3] = {dy * e2[2] - dz * e2[1], dz * e2[0] - dx * e2[2], dx * e2[1] - dy * e2[0]};
    const double det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
    if (std::abs(det) < 1e-300) continue;
    const double inv = 1 / det, s[3] = {ox - a[0], oy - a[1], oz - a[2]};
    const double u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv;
    if (u < 0 || u > 1) continue;
    const double q[3] = {s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2], s[0] * e1[1] - s[1] * e1[0]};
    const double v = (dx * q[0] + dy * q[1] + dz * q[2]) * inv;
    if (v < 0 || u + v > 1) continue;
    const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
    if (t > 0 && t < best_t) best_t = t, best = long(f), bu = u, bv = v;
  }
  if (best >= 0) {
    const lodglobe::Triangle& tr = r.face(uint32_t(best));
    const double b0 = 1 - bu - bv;
    raycast_out[0] = best_t;
    raycast_out[1] = b0, raycast_out[2] = bu, raycast_out[3] = bv;
    for (int i = 0; i < 3; ++i) raycast_out[4 + i] = tr[i];
    raycast_out[7] = b0 * r.value(tr[0]) + bu * r.value(tr[1]) + bv * r.value(tr[2]);
  }
  return best;
}
const double* lg_raycast_result() { return raycast_out; }

}  // extern "C"
