// The progressive stream without Draco: an in-memory base encoder (which reverses the vertex order,
// as edgebreaker would re-order them) stands in for the Draco one, which test_lod_file.cpp uses.
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <random>

#include "../support/small_meshes.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/lod_file.hpp"
#include "lodglobe/stream.hpp"

using namespace lodglobe;

namespace {

EncodedBase reversing_base_encoder(const ScalarMesh& base, const std::vector<int32_t>&) {
  EncodedBase b;
  const uint32_t m = uint32_t(base.vertex_count());
  for (uint32_t i = 0; i < m; ++i) {
    b.decoded_order.push_back(m - 1 - i);
    b.positions.push_back(base.positions[m - 1 - i]);
  }
  for (const Triangle& t : base.triangles) b.triangles.push_back(Triangle{m - 1 - t[0], m - 1 - t[1], m - 1 - t[2]});
  b.bytes = {1, 2, 3};
  return b;
}

ScalarMesh snapped(ScalarMesh mesh, const PositionGrid& grid) {
  snap_positions(mesh.positions, grid);
  return mesh;
}

struct Built {
  ScalarMesh input;
  Hierarchy h;
  EncodedStream s;
  std::vector<int32_t> base_ints;
};

Built build_and_encode(ScalarMesh mesh, const PositionGrid& grid, StreamEncodeOptions so, size_t base = 0, int order_bins = 0,
                       int k = 2) {
  Built b;
  b.input = snapped(std::move(mesh), grid);
  BuildOptions o;
  o.base_vertices = base;
  o.order_bins = order_bins;
  o.k = k;
  b.h = build_hierarchy(b.input, o);
  std::vector<int32_t> ints;
  b.s = encode_stream(b.h, grid, so, [&](const ScalarMesh& m, const std::vector<int32_t>& v) {
    ints = v;
    return reversing_base_encoder(m, v);
  });
  for (uint32_t i : b.s.base.decoded_order) b.base_ints.push_back(ints[i]);
  return b;
}

StreamDecoder base_decoder(const Built& b) {
  StreamDecoder d(b.s.params);
  d.set_base(b.s.base.positions, b.base_ints, b.s.base.triangles);
  return d;
}

ScalarMesh icosphere_field(int level) {
  return testing::icosphere_with(level, [](const Vec3& p) { return std::round(3000 * std::sin(3 * p[0]) * std::cos(2 * p[1]) + 800 * p[2]); });
}

}  // namespace

TEST_CASE("stream: lossless on integer data reproduces every value exactly, plane and sphere") {
  StreamEncodeOptions so;
  so.chunk_records = 64;
  SECTION("sphere") {
    so.lattice_level = GENERATE(-1, 3);
    const Built b = build_and_encode(icosphere_field(3), PositionGrid::for_sphere(16), so);
    REQUIRE(b.s.params.integer_values);
    StreamDecoder d = base_decoder(b);
    d.refine_to(b.h.n(), [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); });
    REQUIRE(d.complete());
    const ScalarMesh out = d.mesh();
    for (size_t s = 0; s < out.vertex_count(); ++s) {
      const uint32_t orig = b.s.stream_to_original[s];
      REQUIRE(out.values[s] == b.input.values[orig]);
      REQUIRE(out.positions[s] == b.input.positions[orig]);
    }
    CHECK(b.s.max_final_error == 0);
  }
  SECTION("plane") {
    ScalarMesh g = testing::jittered_grid(14, 7);
    for (double& v : g.values) v = std::round(v * 1000);
    const Built b = build_and_encode(g, PositionGrid::for_positions(g.positions, 16), so);
    StreamDecoder d = base_decoder(b);
    d.refine_to(b.h.n(), [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); });
    const ScalarMesh out = d.mesh();
    for (size_t s = 0; s < out.vertex_count(); ++s) REQUIRE(out.values[s] == b.input.values[b.s.stream_to_original[s]]);
  }
}

TEST_CASE("stream: on a lattice, positions cost a rank and the polygon of influence is nearly always predicted") {
  StreamEncodeOptions so;
  so.chunk_records = 64;
  const Built seeded = build_and_encode(icosphere_field(4), PositionGrid::for_sphere(16), so);
  so.lattice_level = 4;
  const Built lattice = build_and_encode(icosphere_field(4), PositionGrid::for_sphere(16), so);
  const double R = double(lattice.h.removal_count());
  const StreamSizeStats& st = lattice.s.stats;
  REQUIRE(st.pi_predicted + st.pi_seed_located + st.pi_seed_coded == lattice.h.removal_count());
  // The builder keeps the mesh the sphere's convex hull, so reinsertion is a Bowyer-Watson step.
  CHECK(double(st.pi_predicted) >= 0.9 * R);
  // A rank costs at most log2(n) bits; the seed and the residuals cost more.
  CHECK(st.position_bits / R <= std::log2(double(lattice.h.n())) + 1);
  CHECK(st.connectivity_bits + st.position_bits < 0.6 * (seeded.s.stats.connectivity_bits + seeded.s.stats.position_bits));
  // The metadata says so, and a decoder refuses a lattice that does not fit the data.
  nlohmann::json j = lattice.s.params.to_json();
  REQUIRE(StreamParams::from_json(j).lattice_level == 4);
  j["lattice"]["icosphere"] = 5;
  CHECK_THROWS_WITH(StreamParams::from_json(j), Catch::Contains("not the vertex count of the level-5 lattice"));
  j["lattice"]["icosphere"] = 40;
  CHECK_THROWS_WITH(StreamParams::from_json(j), Catch::Contains("outside 0..11"));
}

TEST_CASE("stream: seed faces near the previous record cost less and decode the same, from any chunk") {
  StreamEncodeOptions so;
  so.chunk_records = 50;
  ScalarMesh g = testing::jittered_grid(30, 3);
  for (double& v : g.values) v = std::round(v * 1000);
  const PositionGrid grid = PositionGrid::for_positions(g.positions, 16);
  // In spatial removal order consecutive records are close, which is what the near code uses.
  const Built near = build_and_encode(g, grid, so, 0, 1);
  so.near_seed = false;
  const Built global = build_and_encode(g, grid, so, 0, 1);
  REQUIRE(near.s.params.near_seed);
  REQUIRE_FALSE(global.s.params.near_seed);
  // (The walk over the polygon is the same; only the seed's part shrinks: 11,880 against 13,864 bits.)
  CHECK(near.s.stats.connectivity_bits < 0.9 * global.s.stats.connectivity_bits);
  auto decode = [](const Built& b) {
    StreamDecoder d = base_decoder(b);
    d.refine_to(b.h.n(), [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); });
    return d.mesh();
  };
  const ScalarMesh a = decode(near), c = decode(global);
  for (size_t s = 0; s < a.vertex_count(); ++s) REQUIRE(a.values[s] == near.input.values[near.s.stream_to_original[s]]);
  CHECK(a.values == c.values);
  // The same mesh; its face slots may be in another order (the polygon is walked from another seed).
  auto sorted_faces = [](std::vector<Triangle> t) {
    for (Triangle& f : t) std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
    std::sort(t.begin(), t.end());
    return t;
  };
  CHECK(sorted_faces(a.triangles) == sorted_faces(c.triangles));
  // A decoder restored at a chunk boundary searches the same faces in the same order.
  auto chunk = [&](size_t i) { return std::span<const uint8_t>(near.s.chunks.at(i)); };
  for (size_t i : {size_t(2), size_t(7)}) {
    StreamDecoder first = base_decoder(near);
    first.refine_to(near.h.m() + i * so.chunk_records, chunk);
    StreamDecoder second(near.s.params);
    second.restore(first.mesh());
    second.refine_to(near.h.n(), chunk);
    REQUIRE(second.mesh().values == a.values);
    REQUIRE(second.mesh().triangles == a.triangles);
  }
  // The parameters say which code the records use; an unknown one is refused.
  nlohmann::json j = near.s.params.to_json();
  CHECK(j.at("seed") == "near");
  CHECK(StreamParams::from_json(j).near_seed);
  CHECK_FALSE(global.s.params.to_json().contains("seed"));
  j["seed"] = "far";
  CHECK_THROWS_WITH(StreamParams::from_json(j), Catch::Contains("not a known seed code"));
}

TEST_CASE("stream: --max-error bounds the final values, and intermediate meshes track the exact hierarchy") {
  StreamEncodeOptions so;
  so.chunk_records = 50;
  so.max_error = 2.5;
  so.lattice_level = GENERATE(-1, 3);  // seed faces and residuals, or lattice ranks
  ScalarMesh mesh = icosphere_field(3);
  for (double& v : mesh.values) v += 0.37;  // not integers
  const Built b = build_and_encode(mesh, PositionGrid::for_sphere(16), so);
  REQUIRE_FALSE(b.s.params.integer_values);
  CHECK(b.s.max_final_error <= 2.5);
  StreamDecoder d = base_decoder(b);
  const double step = b.s.params.value_step;
  for (uint64_t N : {b.h.m() + 10, b.h.m() + 200, uint64_t(b.h.n() - 1)}) {
    d.refine_to(N, [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); });
    const ScalarMesh got = d.mesh();
    std::vector<uint32_t> ids;
    const ScalarMesh want = reconstruct(b.h, N, &ids);
    REQUIRE(got.vertex_count() == want.vertex_count());
    REQUIRE(got.triangle_count() == want.triangle_count());
    // Same vertex set at the same positions; values within a few quantization steps.
    std::vector<int64_t> local(b.h.n(), -1);
    for (size_t i = 0; i < ids.size(); ++i) local[ids[i]] = int64_t(i);
    double worst = 0;
    for (size_t s = 0; s < got.vertex_count(); ++s) {
      const int64_t w = local[b.s.stream_to_original[s]];
      REQUIRE(w >= 0);
      REQUIRE(got.positions[s] == want.positions[size_t(w)]);
      worst = std::max(worst, std::abs(got.values[s] - want.values[size_t(w)]));
    }
    CHECK(worst <= 3 * step * (1 + 1e-9));  // the drift bound (FORMAT.md)
  }
  d.refine_to(b.h.n(), [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); });
  double worst = 0;
  const ScalarMesh out = d.mesh();
  for (size_t s = 0; s < out.vertex_count(); ++s)
    worst = std::max(worst, std::abs(out.values[s] - b.input.values[b.s.stream_to_original[s]]));
  CHECK(worst <= 2.5);
  CHECK(worst == b.s.max_final_error);
}

TEST_CASE("stream: starting at chunk i from the mesh at its start equals sequential decoding") {
  StreamEncodeOptions so;
  so.chunk_records = 40;
  so.lattice_level = GENERATE(-1, 3);
  const Built b = build_and_encode(icosphere_field(3), PositionGrid::for_sphere(14), so);
  auto chunk = [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); };
  StreamDecoder straight = base_decoder(b);
  straight.refine_to(b.h.n(), chunk);
  const ScalarMesh full = straight.mesh();
  for (size_t i : {size_t(1), size_t(5), size_t(9)}) {
    StreamDecoder first = base_decoder(b);
    first.refine_to(b.h.m() + i * so.chunk_records, chunk);
    // From the mesh alone, and (lattice streams) with the lattice points the first decoder holds.
    const std::vector<uint32_t> ids = first.lattice_ids();
    CHECK(ids.size() == (so.lattice_level >= 0 ? first.vertex_count() : 0));
    for (bool with_ids : {false, true}) {
      StreamDecoder second(b.s.params);
      second.restore(first.mesh(), with_ids ? std::span<const uint32_t>(ids) : std::span<const uint32_t>());
      second.refine_to(b.h.n(), chunk);
      const ScalarMesh got = second.mesh();
      REQUIRE(got.positions == full.positions);
      REQUIRE(got.triangles == full.triangles);
      REQUIRE(got.values == full.values);
    }
    if (so.lattice_level >= 0) {
      // Ids that do not match the positions, or too few, are refused.
      std::vector<uint32_t> bad = ids;
      std::swap(bad[3], bad[4]);
      StreamDecoder wrong(b.s.params);
      CHECK_THROWS_WITH(wrong.restore(first.mesh(), bad), Catch::Contains("not the point the snapshot names"));
      bad = ids;
      bad.pop_back();
      StreamDecoder short_ids(b.s.params);
      CHECK_THROWS_WITH(short_ids.restore(first.mesh(), bad), Catch::Contains("lattice ids for a mesh of"));
    }
  }
  // Stopping inside a chunk and going on later is the same as decoding straight through.
  StreamDecoder stop = base_decoder(b);
  stop.refine_to(b.h.m() + 57, chunk);
  stop.refine_to(b.h.m() + 58, chunk);
  stop.refine_to(b.h.n(), chunk);
  REQUIRE(stop.mesh().values == full.values);
}

TEST_CASE("stream: decoding on two threads gives the same meshes, bit for bit, and the same errors", "[threads]") {
  // Sphere with seed faces, sphere on the lattice, plane; K = 1 and 2; more records than the
  // pipeline has slots (64), chunks of 50 so that stops fall inside chunks.
  StreamEncodeOptions so;
  so.chunk_records = 50;
  const int kind = GENERATE(0, 1, 2);
  const int k = GENERATE(1, 2);
  Built b;
  if (kind < 2) {
    so.lattice_level = kind == 1 ? 4 : -1;
    b = build_and_encode(icosphere_field(4), PositionGrid::for_sphere(16), so, 0, 1, k);
  } else {
    ScalarMesh g = testing::jittered_grid(40, 7);
    for (double& v : g.values) v = std::round(v * 1000);
    b = build_and_encode(g, PositionGrid::for_positions(g.positions, 16), so, 0, 1, k);
  }
  INFO("kind " << kind << ", K = " << k << ", " << b.h.removal_count() << " records");
  REQUIRE(b.h.removal_count() > 1000);
  auto chunk = [&](size_t i) { return std::span<const uint8_t>(b.s.chunks.at(i)); };
  StreamDecoder one = base_decoder(b), two = base_decoder(b);
  two.set_pipelined(true);
  REQUIRE(two.pipelined());
  const uint64_t m = b.h.m(), n = b.h.n();
  for (uint64_t N : {m + 1, m + 37, m + 64, m + 65, m + 500, m + 1001, n - 1, n}) {
    one.refine_to(N, chunk);
    two.refine_to(N, chunk);
    const ScalarMesh a = one.mesh(), c = two.mesh();
    REQUIRE(c.positions == a.positions);
    REQUIRE(c.triangles == a.triangles);  // the same face slots too
    REQUIRE(c.values == a.values);        // exactly: the same arithmetic in the same order
  }
  REQUIRE(two.complete());
  // The helper did the work (it is not the one-thread fallback in disguise).
  CHECK(two.helper_records() == n - m);
  CHECK(one.helper_records() == 0);
  const ScalarMesh full = one.mesh();

  // Restored from a snapshot, moved, switched on and off on the way.
  StreamDecoder first = base_decoder(b);
  first.refine_to(m + 7 * so.chunk_records, chunk);
  StreamDecoder restored(b.s.params);
  restored.restore(first.mesh(), first.lattice_ids());
  restored.set_pipelined(true);
  restored.refine_to(m + 7 * so.chunk_records + 123, chunk);
  StreamDecoder moved = std::move(restored);
  moved.refine_to(m + 900, chunk);
  moved.set_pipelined(false);
  moved.refine_to(m + 950, chunk);
  moved.set_pipelined(true);
  moved.refine_to(n, chunk);
  REQUIRE(moved.mesh().values == full.values);
  REQUIRE(moved.mesh().triangles == full.triangles);

  // Two decoders (the browser's two workers): one reads and exports, the other applies the
  // exported records in uneven parts, then the final chunk itself.
  {
    StreamDecoder reader = base_decoder(b), applier = base_decoder(b);
    reader.set_export(true);
    std::mt19937_64 parts(3);
    std::vector<uint8_t> pending;
    size_t offset = 0;
    while (applier.records_applied() < b.h.removal_count()) {
      if (reader.records_applied() < b.h.removal_count() && (pending.size() - offset < 200 || parts() % 3 == 0)) {
        if (!reader.in_chunk()) {
          const size_t i = size_t(reader.records_applied() / so.chunk_records);
          reader.begin_chunk(i, chunk(i));
        }
        reader.step(1 + parts() % 90);
        pending.insert(pending.end(), reader.exported().begin(), reader.exported().end());
        reader.exported().clear();
      }
      size_t consumed = 0;
      const size_t want = 1 + parts() % 70;
      const uint64_t before = applier.records_applied();
      const size_t got = applier.apply_records(std::span<const uint8_t>(pending).subspan(offset), want, &consumed);
      REQUIRE(applier.records_applied() == before + got);
      REQUIRE(got <= want);
      REQUIRE((got > 0 || reader.records_applied() < b.h.removal_count()));  // no stall
      offset += consumed;
    }
    REQUIRE(offset == pending.size());
    const size_t last = size_t(b.s.params.chunk_count() - 1);
    applier.begin_chunk(last, chunk(last));
    applier.step();
    REQUIRE(applier.complete());
    REQUIRE(applier.mesh().values == full.values);
    REQUIRE(applier.mesh().triangles == full.triangles);
    REQUIRE(reader.mesh().triangles == full.triangles);  // the reader's topology too (not its values)
    // Bytes that are not the next records are refused, naming the record, and the decoder stops.
    StreamDecoder wrong = base_decoder(b);
    std::vector<uint8_t> bad(pending.begin(), pending.begin() + 200);
    bad[0] ^= 1;  // another vertex id
    CHECK_THROWS_WITH(wrong.apply_records(bad), Catch::Contains("exported record 0: not the next vertex"));
    CHECK_THROWS_AS(wrong.apply_records(pending), StreamError);
    StreamDecoder truncated = base_decoder(b);
    CHECK_THROWS_WITH(truncated.apply_records(std::span<const uint8_t>(pending).first(20)), Catch::Contains("truncated"));
  }

  // Damage: the same error message (naming the same chunk and record) or the same values.
  std::mt19937_64 rng(11);
  int errors = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<std::vector<uint8_t>> chunks = b.s.chunks;
    auto& c = chunks[size_t(trial) % (chunks.size() - 1)];
    c[rng() % c.size()] ^= uint8_t(1 + rng() % 255);
    auto decode = [&](bool pipelined) {
      StreamDecoder d = base_decoder(b);
      d.set_pipelined(pipelined);
      try {
        d.refine_to(n, [&](size_t i) { return std::span<const uint8_t>(chunks.at(i)); });
      } catch (const StreamError& e) {
        CHECK_THROWS_AS(d.step(), StreamError);  // and it refuses to go on
        return std::string(e.what());
      }
      return std::string("values ") + std::to_string(std::hash<std::string>{}(std::string(
                                          reinterpret_cast<const char*>(d.mesh().values.data()), d.mesh().values.size() * 8)));
    };
    const std::string a = decode(false), c2 = decode(true);
    CHECK(a == c2);
    errors += a.rfind("values ", 0) == 0 ? 0 : 1;
  }
  CHECK(errors > 20);
}

TEST_CASE("stream: the same input gives the same bytes") {
  StreamEncodeOptions so;
  so.chunk_records = 100;
  so.lattice_level = GENERATE(-1, 3);
  const Built a = build_and_encode(icosphere_field(3), PositionGrid::for_sphere(16), so);
  const Built b = build_and_encode(icosphere_field(3), PositionGrid::for_sphere(16), so);
  REQUIRE(a.s.chunks == b.s.chunks);
}

TEST_CASE("stream: corrupt chunks give an error naming the chunk and record, never a crash") {
  StreamEncodeOptions so;
  so.chunk_records = 64;
  so.lattice_level = GENERATE(-1, 3);
  const Built b = build_and_encode(icosphere_field(3), PositionGrid::for_sphere(16), so);
  std::mt19937_64 rng(5);
  int errors = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<std::vector<uint8_t>> chunks = b.s.chunks;
    auto& c = chunks[size_t(trial) % (chunks.size() - 1)];
    if (trial % 3 == 0) c.resize(c.size() / 2);  // truncated
    else c[rng() % c.size()] ^= uint8_t(1 + rng() % 255);
    StreamDecoder d = base_decoder(b);
    try {
      d.refine_to(b.h.n(), [&](size_t i) { return std::span<const uint8_t>(chunks.at(i)); });
    } catch (const StreamError& e) {
      ++errors;
      CHECK(std::string(e.what()).find("chunk ") != std::string::npos);
    }
  }
  // Most corruptions are caught by the decoder itself (the file's CRCs catch the rest).
  CHECK(errors > 100);
}

TEST_CASE("lod container: round trip, and every kind of damage is refused with a clear error") {
  StreamEncodeOptions so;
  so.chunk_records = 64;
  const Built b = build_and_encode(icosphere_field(2), PositionGrid::for_sphere(16), so);
  nlohmann::json md = {{"name", "t"}, {"stream", b.s.params.to_json()}};
  const std::vector<uint8_t> bytes = assemble_lod(md, b.s.base.bytes, b.s.chunks);
  const LodFile f = LodFile::from_bytes("t.lod", bytes);
  REQUIRE(f.n() == b.h.n());
  REQUIRE(f.m() == b.h.m());
  REQUIRE(f.chunk_count() == b.s.chunks.size());
  for (size_t i = 0; i < f.chunk_count(); ++i) {
    auto c = f.chunk_bytes(i);
    REQUIRE(std::vector<uint8_t>(c.begin(), c.end()) == b.s.chunks[i]);
  }
  auto refused = [&](std::vector<uint8_t> bad, const std::string& expect) {
    try {
      LodFile::from_bytes("bad.lod", std::move(bad));
      FAIL("accepted a damaged file (" << expect << ")");
    } catch (const InputError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(expect) != std::string::npos);
    }
  };
  refused(std::vector<uint8_t>(bytes.begin(), bytes.begin() + 40), "too short");
  refused(std::vector<uint8_t>(bytes.begin(), bytes.end() - 3), "truncated");
  auto magic = bytes;
  magic[0] = 'X';
  refused(magic, "magic");
  auto version = bytes;
  version[8] = 9;
  refused(version, "version");
  auto chunk = bytes;
  *(chunk.end() - 2) ^= 0x10;
  refused(chunk, "CRC");
  auto meta = bytes;
  meta[60] ^= 0x01;
  refused(meta, "header CRC");
  // A small file that declares a huge mesh (a decoder would allocate for n vertices) is refused.
  {
    StreamParams big = b.s.params;
    big.n = uint64_t(1) << 31;
    big.chunk_records = 1u << 20;
    std::vector<std::vector<uint8_t>> tiny(big.chunk_count(), std::vector<uint8_t>(4, 0));
    refused(assemble_lod({{"stream", big.to_json()}}, b.s.base.bytes, tiny), "cannot fit");
  }
  auto count = bytes;
  REQUIRE(count.size() > 64);
  for (size_t i = 28; i < 31; ++i) count.at(i) = 0xFF;
  refused(count, "chunk count");
}
