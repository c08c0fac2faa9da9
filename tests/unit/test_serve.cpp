// The server's socket-free parts: the mesh cache (LRU in bytes, single-flight), byte ranges,
// ETag matching, Accept-Encoding, static path resolution, WebSocket frame headers. (Sockets: tests/integration/serve_test.sh.)
#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <thread>

#include "gzip.hpp"
#include "keyframes.hpp"
#include "lodglobe/grid.hpp"
#include "lodglobe/hierarchy.hpp"
#include "lodglobe/icosphere.hpp"
#include "lodglobe/lod_writer.hpp"
#include "mesh_cache.hpp"
#include "router.hpp"
#include "static_files.hpp"
#include "stream_protocol.hpp"
#include "../support/temp_dir.hpp"

using namespace lodglobe::serve;

namespace {
Blob blob(size_t n) { return std::make_shared<const std::string>(n, 'x'); }
const MeshCache::Spawn inline_spawn = [](std::function<void()> f) { f(); };
}  // namespace

TEST_CASE("mesh cache: hits, LRU eviction by bytes, oversize entries not kept", "[serve]") {
  MeshCache c(100);
  int computed = 0;
  auto get = [&](const std::string& k, size_t size) {
    Blob got;
    c.get(k, [&] { ++computed; return blob(size); }, [&](Blob b, std::exception_ptr) { got = b; }, inline_spawn);
    return got;
  };
  CHECK(get("a", 40)->size() == 40);
  CHECK(get("a", 40)->size() == 40);
  CHECK(computed == 1);
  get("b", 40);
  get("a", 40);  // a is now the most recent
  get("c", 40);  // over 100 bytes: b (least recent) goes
  CHECK(c.stats().bytes == 80);
  computed = 0;
  get("a", 40);
  CHECK(computed == 0);
  get("b", 40);
  CHECK(computed == 1);
  get("huge", 500);
  CHECK(c.stats().bytes <= 100);
  CHECK(c.stats().entries == 2);
}

TEST_CASE("mesh cache: identical requests in flight are computed once", "[serve]") {
  MeshCache c(1 << 20);
  std::vector<std::function<void()>> pending;
  const MeshCache::Spawn deferred = [&](std::function<void()> f) { pending.push_back(std::move(f)); };
  int computed = 0, delivered = 0;
  for (int i = 0; i < 5; ++i)
    c.get("k", [&] { ++computed; return blob(10); }, [&](Blob b, std::exception_ptr e) { delivered += b && !e; }, deferred);
  REQUIRE(pending.size() == 1);
  CHECK(c.stats().joins == 4);
  pending[0]();
  CHECK(computed == 1);
  CHECK(delivered == 5);
  // A failure reaches every waiter and is not cached.
  pending.clear();
  int errors = 0;
  for (int i = 0; i < 3; ++i)
    c.get("bad", [&]() -> Blob { throw std::runtime_error("no"); }, [&](Blob, std::exception_ptr e) { errors += bool(e); }, deferred);
  pending[0]();
  CHECK(errors == 3);
  CHECK(c.stats().entries == 1);
}

TEST_CASE("byte ranges, ETags, Accept-Encoding", "[serve]") {
  auto r = parse_range("bytes=0-9", 100);
  REQUIRE(r);
  CHECK((r->first == 0 && r->last == 9 && !r->unsatisfiable));
  r = parse_range("bytes=90-", 100);
  CHECK((r && r->first == 90 && r->last == 99));
  r = parse_range("bytes=-10", 100);
  CHECK((r && r->first == 90 && r->last == 99));
  r = parse_range("bytes=50-5000", 100);
  CHECK((r && r->last == 99));
  CHECK(parse_range("bytes=100-", 100)->unsatisfiable);
  CHECK(!parse_range("bytes=0-1,5-6", 100));  // several ranges: the whole body
  CHECK(!parse_range("items=0-1", 100));
  CHECK(!parse_range("bytes=9-1", 100));
  CHECK(etag_matches("\"a\", \"b\"", "\"b\""));
  CHECK(etag_matches("W/\"b\"", "\"b\""));
  CHECK(etag_matches("*", "\"x\""));
  CHECK(!etag_matches("\"a\"", "\"b\""));
  CHECK(accepts_gzip("gzip, deflate, br"));
  CHECK(accepts_gzip("br;q=1.0, gzip;q=0.8"));
  CHECK(!accepts_gzip("gzip;q=0"));
  CHECK(!accepts_gzip("identity"));
  CHECK(gzip_compress(std::string(1000, 'a')).size() < 100);
}

TEST_CASE("static files: traversal refused, MIME types", "[serve]") {
  namespace fs = std::filesystem;
  // A fresh directory: a fixed name would collide with another run of the tests (the sanitizer
  // build's, another checkout's) on the same machine.
  const lodglobe::testing::TempDir tmp("static");
  const fs::path root = tmp.path;
  fs::create_directories(root / "web" / "js");
  std::ofstream(root / "web" / "index.html") << "hi";
  std::ofstream(root / "web" / "js" / "a.mjs") << "x";
  std::ofstream(root / "secret") << "s";
  fs::create_symlink(root / "secret", root / "web" / "link");
  const fs::path web = root / "web";
  CHECK(resolve_static(web, "/").kind == StaticLookup::found);
  CHECK(resolve_static(web, "/js/a.mjs").kind == StaticLookup::found);
  CHECK(resolve_static(web, "/js/").kind == StaticLookup::not_found);
  for (const char* bad : {"/../secret", "/js/../../secret", "/%2e%2e/secret", "/%2E%2E%2Fsecret", "/..%2fsecret", "/link",
                          "/%5c..%5csecret", "/a%00b", "/%zz"})
    CHECK(resolve_static(web, bad).kind != StaticLookup::found);
  CHECK(mime_type("a.wasm") == "application/wasm");
  CHECK(mime_type("a.MJS").substr(0, 15) == "text/javascript");
  CHECK(mime_type("index.html").substr(0, 9) == "text/html");
  CHECK(mime_type("noext") == "application/octet-stream");
}

namespace {
// A small .lod (etopo20 on the level-4 icosphere, 2,562 vertices) in chunks of 128 records, so
// that a request can fall between, on and right after chunk boundaries.
lodglobe::LodDataset small_lod(const lodglobe::testing::TempDir& dir, bool lattice = false) {
  using namespace lodglobe;
  const LatLonGrid grid = read_netcdf_grid(parse_grid_spec("/usr/share/ferret-vis/data/etopo20.cdf:ROSE"));
  ScalarMesh input = make_icosphere(4);
  input.values = sample_grid(grid, input.positions, false);
  const PositionGrid pg = stream_grid(Domain::sphere, input.positions, 16);
  snap_positions(input.positions, pg);
  BuildOptions o;
  o.base_vertices = 200;
  const Hierarchy h = build_hierarchy(input, o);
  LodWriteOptions wo;
  wo.stream.chunk_records = 128;
  if (lattice) wo.stream.lattice_level = 4;  // records name level-4 lattice points
  const std::string path = dir.file("small.lod");
  write_lod(path, h, input, pg, {{"name", "small"}, {"radius", 6371000.0}}, wo);
  return LodDataset::open(path);
}

bool same_mesh(const lodglobe::ScalarMesh& a, const lodglobe::ScalarMesh& b) {
  return a.domain == b.domain && a.radius == b.radius && a.positions == b.positions && a.values == b.values &&
         a.triangles == b.triangles && a.keep == b.keep;
}
}  // namespace

TEST_CASE("keyframes: meshes decoded from kept chunk boundaries equal mesh_at, in any order", "[serve]") {
  const lodglobe::testing::TempDir dir("keyframes");
  // Without a lattice, and with one (keyframes then carry each vertex's lattice point).
  const bool lattice = GENERATE(false, true);
  INFO("lattice " << lattice);
  const lodglobe::LodDataset lod = small_lod(dir, lattice);
  REQUIRE((lod.params().lattice_level >= 0) == lattice);
  const uint64_t m = lod.m(), n = lod.n(), cr = 128;
  REQUIRE(n - m > 6 * cr);
  KeyframeCache kc(64u << 20);
  // Between boundaries, on one, just past one, back down, the ends, and n (final corrections).
  const std::vector<uint64_t> counts = {m + 5 * cr + 37, m + 5 * cr + 90, m + 5 * cr, m + 5 * cr + 1, m + 2 * cr + 3,
                                        m, m + 1, n - 1, n, m + 6 * cr - 1, n};
  for (uint64_t v : counts) {
    INFO("vertices " << v);
    REQUIRE(same_mesh(kc.mesh_at("small", lod, v), lod.mesh_at(v)));
  }
  const KeyframeCache::Stats st = kc.stats();
  CHECK(st.hits > 0);  // e.g. m + 5cr + 90 starts at m + 5cr, kept by the request before it
  // Every decode here is short (< 16,384 records, the default threshold): one thread.
  CHECK(st.records_on_two_threads == 0);
  CHECK(st.entries > 0);
  CHECK(st.bytes <= st.budget);
  // The second request decoded only from the boundary the first one kept.
  KeyframeCache fresh(64u << 20);
  (void)fresh.mesh_at("small", lod, m + 5 * cr + 37);
  const uint64_t first = fresh.stats().records_decoded;
  (void)fresh.mesh_at("small", lod, m + 5 * cr + 90);
  CHECK(first == 5 * cr + 37);
  CHECK(fresh.stats().records_decoded - first == 90);
  CHECK(fresh.stats().hits == 1);
  CHECK_THROWS(kc.mesh_at("small", lod, n + 1));
}

TEST_CASE("keyframes: a long decode alone in flight takes a second thread, with the same mesh", "[serve][threads]") {
  const lodglobe::testing::TempDir dir("keyframes-two");
  const lodglobe::LodDataset lod = small_lod(dir, true);
  const uint64_t m = lod.m(), n = lod.n();
  KeyframeCache two(64u << 20), one(64u << 20);
  two.set_two_threads_when_alone(true, 1000);  // this stream is small: a lower threshold
  one.set_two_threads_when_alone(false);
  REQUIRE(n - 1 - m >= 1000);
  REQUIRE(same_mesh(two.mesh_at("small", lod, n - 1), lod.mesh_at(n - 1)));
  REQUIRE(same_mesh(one.mesh_at("small", lod, n - 1), lod.mesh_at(n - 1)));
  CHECK(two.stats().records_on_two_threads == n - 1 - m);
  CHECK(one.stats().records_on_two_threads == 0);
  CHECK(one.stats().records_decoded == n - 1 - m);
}

// What the server does with many requests in flight: the cache's lock, the keyframes shared between
// decodes, the shared lattice and its lazily built table, and a decode that takes a helper thread
// when it happens to be alone. Under ThreadSanitizer (make test-tsan) a data race fails the test.
TEST_CASE("keyframes: requests from several threads at once get the meshes of one thread", "[serve][threads]") {
  const lodglobe::testing::TempDir dir("keyframes-threads");
  const lodglobe::LodDataset lod = small_lod(dir, true);
  const uint64_t m = lod.m(), n = lod.n();
  // Counts spread over the stream, some on chunk boundaries (128 records), asked in different
  // orders by each thread so that decodes start from keyframes other threads kept.
  std::vector<uint64_t> counts;
  for (uint64_t i = 0; i < 8; ++i) counts.push_back(m + 1 + (n - m - 1) * i / 7);
  counts.push_back(m + 128);
  counts.push_back(m + 3 * 128 + 5);
  std::vector<lodglobe::ScalarMesh> expected;
  for (uint64_t c : counts) expected.push_back(lod.mesh_at(c));
  KeyframeCache kc(64u << 20);
  kc.set_two_threads_when_alone(true, 200);
  constexpr int kThreads = 4;
  std::atomic<int> wrong{0}, failed{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (size_t j = 0; j < counts.size(); ++j) {
        const size_t i = (j * (2 * t + 1) + t) % counts.size();
        try {
          if (!same_mesh(kc.mesh_at("small", lod, counts[i]), expected[i])) ++wrong;
        } catch (...) {
          ++failed;
        }
      }
    });
  for (auto& th : threads) th.join();
  CHECK(wrong == 0);
  CHECK(failed == 0);
  const auto st = kc.stats();
  CHECK(st.hits + st.misses == kThreads * counts.size());
  CHECK(st.hits > 0);
}

TEST_CASE("keyframes: a request from the base also keeps boundaries at doubling vertex counts below it", "[serve]") {
  const lodglobe::testing::TempDir dir("keyframes-doubling");
  const lodglobe::LodDataset lod = small_lod(dir, true);
  const uint64_t m = lod.m(), n = lod.n(), cr = 128;
  KeyframeCache kc(64u << 20);
  const uint64_t far = n - 1;
  REQUIRE(same_mesh(kc.mesh_at("small", lod, far), lod.mesh_at(far)));
  const KeyframeCache::Stats first = kc.stats();
  CHECK(first.records_decoded == far - m);  // the keyframes on the way cost no extra decoding
  // The boundary below n - 1, and one at or above each doubling from m below it.
  uint64_t expected = 1;
  for (uint64_t last = m, boundary = m + (far - m) / cr * cr;;) {
    const uint64_t b = m + (2 * last - m + cr - 1) / cr * cr;
    if (b >= boundary) break;
    ++expected;
    last = b;
  }
  CHECK(first.entries == expected);
  REQUIRE(expected >= 2);
  // Any count below is then decoded from a kept mesh at least half its own, and is still exact.
  for (uint64_t v : {m + 2 * cr + 7, (m + far) / 2, m + 1}) {
    INFO("vertices " << v);
    const uint64_t before = kc.stats().records_decoded;
    REQUIRE(same_mesh(kc.mesh_at("small", lod, v), lod.mesh_at(v)));
    const uint64_t decoded = kc.stats().records_decoded - before;
    CHECK(decoded <= std::max<uint64_t>(cr, (v + 1) / 2));
  }
}

TEST_CASE("keyframes: a decode stops between chunks once cancelled, and what it kept stays exact", "[serve]") {
  const lodglobe::testing::TempDir dir("keyframes-cancel");
  const lodglobe::LodDataset lod = small_lod(dir, false);
  const uint64_t m = lod.m(), n = lod.n();
  KeyframeCache kc(64u << 20);
  std::atomic<bool> cancel{true};
  CHECK_THROWS_AS(kc.mesh_at("small", lod, n, &cancel), DecodeCancelled);
  CHECK(kc.stats().records_decoded == 0);
  cancel = false;
  CHECK(same_mesh(kc.mesh_at("small", lod, n, &cancel), lod.mesh_at(n)));
  CHECK(same_mesh(kc.mesh_at("small", lod, m + 1, &cancel), lod.mesh_at(m + 1)));
}

TEST_CASE("keyframes: the byte budget bounds what is kept, and 0 keeps nothing", "[serve]") {
  const lodglobe::testing::TempDir dir("keyframes-budget");
  const lodglobe::LodDataset lod = small_lod(dir);
  const uint64_t m = lod.m(), cr = 128;
  KeyframeCache none(0);
  for (uint64_t v : {m + cr + 10, m + 3 * cr + 10}) REQUIRE(same_mesh(none.mesh_at("small", lod, v), lod.mesh_at(v)));
  CHECK(none.stats().entries == 0);
  CHECK(none.stats().hits == 0);
  // Room for about one keyframe of ~m + 3cr vertices: keeping a second one evicts the first.
  const size_t one = KeyframeCache::keyframe_bytes({lod.mesh_at(m + 3 * cr), {}});
  KeyframeCache small(one + one / 2);
  for (uint64_t v : {m + 3 * cr + 10, m + 2 * cr + 10, m + 3 * cr + 20}) REQUIRE(same_mesh(small.mesh_at("small", lod, v), lod.mesh_at(v)));
  const KeyframeCache::Stats st = small.stats();
  CHECK(st.bytes <= st.budget);
  CHECK(st.evictions >= 1);
  CHECK(st.entries == 1);
}

TEST_CASE("websocket frame headers: FIN, opcode, the shortest length (RFC 6455, 5.2)", "[serve]") {
  uint8_t h[kWebSocketFrameHeaderMax];
  // The RFC's own example: an unmasked text frame "Hello" is 0x81 0x05.
  REQUIRE(websocket_frame_header(h, false, 5) == 2);
  CHECK((h[0] == 0x81 && h[1] == 0x05));
  REQUIRE(websocket_frame_header(h, true, 125) == 2);
  CHECK((h[0] == 0x82 && h[1] == 125));
  // 256 bytes: 0x7E then 16 bits, network order (the RFC's "256 bytes binary message").
  REQUIRE(websocket_frame_header(h, true, 256) == 4);
  CHECK((h[1] == 126 && h[2] == 0x01 && h[3] == 0x00));
  REQUIRE(websocket_frame_header(h, true, 65535) == 4);
  CHECK((h[2] == 0xff && h[3] == 0xff));
  // 64 KiB: 0x7F then 64 bits (the RFC's example).
  REQUIRE(websocket_frame_header(h, true, 65536) == 10);
  const uint8_t want[10] = {0x82, 127, 0, 0, 0, 0, 0, 0x01, 0x00, 0x00};
  CHECK(std::equal(h, h + 10, want));
}
