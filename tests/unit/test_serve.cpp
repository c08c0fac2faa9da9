// The server's socket-free parts: the mesh cache (LRU in bytes, single-flight), byte ranges,
// ETag matching, Accept-Encoding, static path resolution. (Sockets: tests/integration/serve_test.sh.)
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <thread>

#include "gzip.hpp"
#include "mesh_cache.hpp"
#include "router.hpp"
#include "static_files.hpp"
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
