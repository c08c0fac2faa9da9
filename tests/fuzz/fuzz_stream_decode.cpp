// libFuzzer target: the stream decoder (StreamDecoder::begin_chunk / step) on fuzzed chunk bytes,
// in the context of a real stream.
//
// A chunk only means something on top of the mesh its predecessors built, so the context is fixed:
// a small real .lod (LODGLOBE_FUZZ_LOD) and its decoded base mesh (LODGLOBE_FUZZ_BASE, written by
// refine_probe, because decoding the Draco base needs Draco, which this build leaves out). The
// fuzzer input picks the chunk and how the decoder is driven, and supplies the chunk's bytes:
//
//   byte 0   low 7 bits: the chunk index (mod chunk count); bit 7: after a decode error, keep
//            calling the decoder (step, then begin_chunk of the next chunk), as a careless client
//            would: it must keep refusing with StreamError rather than crash
//   byte 1   low 7 bits: records per step() call (0 = the whole chunk at once): the decoder must
//            be resumable inside a chunk, so short steps are a separate path worth covering;
//            bit 7: decode on two threads (StreamDecoder::set_pipelined), whose failures come
//            from the helper and must stop the decoder the same way
//   rest     the chunk's bytes
//
// Chunk 0 is decoded on top of the real base mesh (set_base); chunk i > 0 on top of restore() from
// a snapshot of the real decoder at that chunk boundary, taken once at start-up. Replaying the
// real chunks before i from the base instead would be the same code at ~1 ms per record under
// ASan, i.e. a handful of runs per second.
//
// After the fuzzed chunk, if it decoded, the decoder goes on with the next real chunk (which will
// usually no longer fit the mesh: the mismatch a client can meet), and with the real final chunk
// if that brings it to the end of the records; it stops there to keep each run short. mesh() is
// then taken in every case, error or not.
//
// Expected outcomes: success, or StreamError/InputError. A sanitizer report, any other exception,
// a step() that makes no progress, or a mesh() with dangling indices is a bug.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "lodglobe/lod_file.hpp"
#include "lodglobe/stream.hpp"

namespace {

struct Context {
  std::optional<lodglobe::LodFile> file;
  lodglobe::StreamParams params;
  std::vector<lodglobe::Vec3> base_positions;
  std::vector<int32_t> base_values;
  std::vector<lodglobe::Triangle> base_triangles;
  size_t record_chunks = 0;
  // snapshots[i]: the decoder's mesh() just before record chunk i (i >= 1).
  std::vector<lodglobe::ScalarMesh> snapshots;
};
Context* ctx = nullptr;

[[noreturn]] void die(const char* what, const char* detail = "") {
  std::fprintf(stderr, "fuzz_stream_decode: %s%s\n", what, detail);
  std::exit(1);
}

// base.bin as refine_probe writes it: u64 m, u64 t, m*3 f64 positions, m i32 values, t*3 u32.
void read_base(const char* path, Context& c) {
  std::ifstream in(path, std::ios::binary);
  if (!in) die("cannot open ", path);
  uint64_t m = 0, t = 0;
  in.read(reinterpret_cast<char*>(&m), 8);
  in.read(reinterpret_cast<char*>(&t), 8);
  if (!in || m != c.params.m || t > 16 * m) die("base mesh dump does not match the stream: ", path);
  c.base_positions.resize(m);
  c.base_values.resize(m);
  c.base_triangles.resize(t);
  in.read(reinterpret_cast<char*>(c.base_positions.data()), std::streamsize(m * 24));
  in.read(reinterpret_cast<char*>(c.base_values.data()), std::streamsize(m * 4));
  in.read(reinterpret_cast<char*>(c.base_triangles.data()), std::streamsize(t * 12));
  if (!in) die("base mesh dump is truncated: ", path);
}

void set_base(lodglobe::StreamDecoder& dec) {
  dec.set_base(ctx->base_positions, ctx->base_values, ctx->base_triangles);
}

// Decodes real record chunk i in full (the context must decode; anything else is a broken setup).
void decode_real(lodglobe::StreamDecoder& dec, size_t i) {
  dec.begin_chunk(i, ctx->file->chunk_bytes(i));
  while (dec.in_chunk()) dec.step();
}

// Decodes chunk `index` from `bytes` in steps of `per_step` records.
void drive(lodglobe::StreamDecoder& dec, size_t index, std::span<const uint8_t> bytes, size_t per_step) {
  const bool final_chunk = index == ctx->record_chunks;
  dec.begin_chunk(index, bytes);
  while (dec.in_chunk()) {
    const uint64_t before = dec.vertex_count();
    dec.step(per_step);
    // A record chunk's step must apply at least one record; the final chunk ends in one step.
    if (dec.in_chunk() && (final_chunk || dec.vertex_count() == before)) __builtin_trap();
  }
}

void check_mesh(const lodglobe::ScalarMesh& mesh) {
  if (mesh.values.size() != mesh.positions.size()) __builtin_trap();
  for (const lodglobe::Triangle& t : mesh.triangles)
    for (uint32_t v : t)
      if (v >= mesh.positions.size()) __builtin_trap();
}

// The seed corpus: every real chunk, with and without the keep-going bit, decoded whole and in
// short steps. Written by the harness because it has the file parsed already (run.sh has no
// parser for the chunk index).
void write_seeds(const std::string& dir) {
  for (size_t i = 0; i <= ctx->record_chunks; ++i) {
    const auto chunk = ctx->file->chunk_bytes(i);
    for (const uint8_t sel : {uint8_t(i), uint8_t(i | 0x80)})
      for (const uint8_t per_step : {uint8_t(0), uint8_t(5), uint8_t(0x80), uint8_t(0x85)}) {
        const std::string path = dir + "/chunk" + std::to_string(i) + "-" + std::to_string(sel) + "-" + std::to_string(per_step);
        std::ofstream out(path, std::ios::binary);
        out.put(char(sel)).put(char(per_step));
        out.write(reinterpret_cast<const char*>(chunk.data()), std::streamsize(chunk.size()));
        if (!out) die("cannot write ", path.c_str());
      }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* lod = std::getenv("LODGLOBE_FUZZ_LOD");
  const char* base = std::getenv("LODGLOBE_FUZZ_BASE");
  if (!lod || !base) die("set LODGLOBE_FUZZ_LOD (a small .lod) and LODGLOBE_FUZZ_BASE (its base.bin from refine_probe)");
  ctx = new Context;
  try {
    ctx->file = lodglobe::LodFile::open(lod);
    ctx->params = lodglobe::StreamParams::from_json(ctx->file->metadata().at("stream"));
    read_base(base, *ctx);
    ctx->record_chunks = size_t(ctx->params.chunk_count() - 1);
    // The selector has 7 bits for the chunk; a bigger context would leave chunks unreachable.
    if (ctx->record_chunks + 1 > 128) die("the context stream has more than 128 chunks: use a smaller one");
    // Decode the whole real stream once: it proves the context is sound and yields the snapshot
    // at every chunk boundary.
    lodglobe::StreamDecoder dec(ctx->params);
    set_base(dec);
    ctx->snapshots.resize(ctx->record_chunks);
    for (size_t i = 0; i < ctx->record_chunks; ++i) {
      if (i > 0) ctx->snapshots[i] = dec.mesh();
      decode_real(dec, i);
    }
    dec.begin_chunk(ctx->record_chunks, ctx->file->chunk_bytes(ctx->record_chunks));
    dec.step();
    if (!dec.complete()) die("the real stream does not decode completely: ", lod);
  } catch (const std::exception& e) {
    die("cannot set up the context: ", e.what());
  }
  if (const char* dir = std::getenv("LODGLOBE_FUZZ_WRITE_SEEDS")) {
    write_seeds(dir);
    std::exit(0);
  }
  std::fprintf(stderr, "fuzz_stream_decode: context n = %llu, m = %llu, %zu record chunks + final\n",
               (unsigned long long)ctx->params.n, (unsigned long long)ctx->params.m, ctx->record_chunks);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const size_t chunks = ctx->record_chunks + 1;
  const size_t index = size_t(data[0] & 0x7F) % chunks;
  const bool keep_going = (data[0] & 0x80) != 0;
  const size_t per_step = (data[1] & 0x7F) == 0 ? SIZE_MAX : size_t(data[1] & 0x7F);
  const bool pipelined = (data[1] & 0x80) != 0;
  // An exact-size copy, so that ASan sees any read past the chunk's end.
  const std::vector<uint8_t> bytes(data + 2, data + size);

  lodglobe::StreamDecoder dec(ctx->params);
  dec.set_pipelined(pipelined);
  // Bring the decoder to the start of chunk `index` with the real stream. This must not fail.
  try {
    if (index == 0) {
      set_base(dec);
    } else if (index < ctx->record_chunks) {
      dec.restore(ctx->snapshots[index]);
    } else {
      // The final chunk: restore() only takes chunk boundaries, and the last record chunk may be
      // short, so restore before it and decode it.
      const size_t last = ctx->record_chunks - 1;
      if (last == 0) set_base(dec);
      else dec.restore(ctx->snapshots[last]);
      decode_real(dec, last);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "setup failed: %s\n", e.what());
    __builtin_trap();
  }

  try {
    drive(dec, index, bytes, per_step);
    // The fuzzed chunk decoded: the next real record chunk, then the final chunk if at the end.
    if (index + 1 < ctx->record_chunks) drive(dec, index + 1, ctx->file->chunk_bytes(index + 1), per_step);
    if (dec.records_applied() == ctx->params.record_count() && !dec.complete())
      drive(dec, ctx->record_chunks, ctx->file->chunk_bytes(ctx->record_chunks), per_step);
  } catch (const lodglobe::InputError&) {
    // StreamError (an InputError) is the expected outcome for corrupt bytes.
    if (keep_going) {
      try {
        dec.step(per_step);
      } catch (const lodglobe::InputError&) {
      }
      try {
        if (!dec.in_chunk()) dec.begin_chunk(index + 1, ctx->file->chunk_bytes(std::min(index + 1, ctx->record_chunks)));
        dec.step(per_step);
      } catch (const lodglobe::InputError&) {
      }
    }
  }
  check_mesh(dec.mesh());
  return 0;
}
