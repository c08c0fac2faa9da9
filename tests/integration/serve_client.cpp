// A WebSocket (and raw TCP) client for the `lodglobe serve` tests, synchronous Beast.
//   serve_client stream-checks HOST PORT ID FILE.lod   the stream protocol end to end (see below)
//   serve_client hold HOST PORT ID                     open a stream, wait for the server to close it;
//                                                      exit 0 when it closes with 1001 (going away)
//   serve_client slowloris HOST PORT MAX_SECONDS       drip a request head; exit 0 when the server
//                                                      cuts the connection within MAX_SECONDS
// stream-checks decodes what arrives with the codec's StreamDecoder and compares it with
// LodDataset::mesh_at on the same file: a straight stream to the end, a stream stopped at a
// target, one resumed from the middle on a second connection, the client messages (target,
// pause/resume, from), and the refusals (bad message → 1008, oversize → 1009, bad query → 400).
#include <poll.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "lodglobe/lod_dataset.hpp"

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
using namespace lodglobe;

namespace {

int failures = 0, passes = 0;
void check(bool ok, const std::string& what) {
  if (ok) {
    passes++;
  } else {
    failures++;
    std::printf("FAIL: %s\n", what.c_str());
  }
}

struct Client {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
};

std::unique_ptr<Client> connect(const std::string& host, const std::string& port, const std::string& target,
                                http::status* status = nullptr) {
  auto c = std::make_unique<Client>();
  tcp::resolver r(c->ioc);
  net::connect(c->ws.next_layer(), r.resolve(host, port));
  c->ws.read_message_max(64u << 20);
  websocket::response_type res;
  beast::error_code ec;
  c->ws.handshake(res, host + ":" + port, target, ec);
  if (status) *status = res.result();
  if (ec) return nullptr;
  return c;
}

struct Msg {
  bool text = false;
  std::string data;
};
Msg read(Client& c) {
  beast::flat_buffer b;
  c.ws.read(b);
  return {c.ws.got_text(), beast::buffers_to_string(b.data())};
}

struct Frame {
  uint8_t type = 0;
  uint32_t chunk = 0, first = 0, count = 0;
  std::string payload;
};
Frame parse_frame(const std::string& s) {
  Frame f;
  if (s.size() < 16) throw std::runtime_error("binary message shorter than its header");
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = v << 8 | uint8_t(s[at + size_t(i)]);
    return v;
  };
  f.type = uint8_t(s[0]);
  const size_t header = uint8_t(s[2]) | uint8_t(s[3]) << 8;
  if (s[1] != 1 || header != 16) throw std::runtime_error("unexpected frame header version or size");
  f.chunk = u32(4);
  f.first = u32(8);
  f.count = u32(12);
  f.payload = s.substr(header);
  return f;
}

bool same_bytes(const std::string& a, std::span<const uint8_t> b) {
  return a.size() == b.size() && std::equal(b.begin(), b.end(), reinterpret_cast<const uint8_t*>(a.data()));
}

bool same_mesh(const ScalarMesh& a, const ScalarMesh& b) {
  return a.positions == b.positions && a.values == b.values && a.triangles == b.triangles;
}

// Reads hello, base (when expected) and batches until "done"; applies each batch to `dec` up to
// `upto` vertices (a target inside a chunk stops mid-chunk). Returns the done message.
struct Received {
  json hello, done;
  std::vector<uint32_t> chunks;
  bool got_base = false;
};
Received receive(Client& c, const LodFile& f, StreamDecoder& dec, uint64_t upto, bool expect_hello = true) {
  Received r;
  if (expect_hello) {
    Msg h = read(c);
    check(h.text, "the first message is text (hello)");
    r.hello = json::parse(h.data);
  }
  std::vector<std::string> keep;  // the decoder reads a chunk's bytes while inside it
  for (;;) {
    Msg m = read(c);
    if (m.text) {
      json j = json::parse(m.data);
      if (j.value("type", "") == "done") {
        r.done = j;
        return r;
      }
      check(false, "unexpected text message " + m.data);
      return r;
    }
    Frame fr = parse_frame(m.data);
    if (fr.type == 1) {
      r.got_base = true;
      check(same_bytes(fr.payload, f.base_bytes()), "base bytes equal the file's base");
      continue;
    }
    check(fr.type == 2, "binary message type is 1 or 2");
    check(fr.chunk < f.chunk_count(), "chunk index in range");
    const ChunkInfo& ci = f.chunk(fr.chunk);
    check(fr.first == ci.first_record && fr.count == ci.record_count, "frame header matches the chunk index");
    check(same_bytes(fr.payload, f.chunk_bytes(fr.chunk)), "chunk " + std::to_string(fr.chunk) + " bytes equal the file's");
    r.chunks.push_back(fr.chunk);
    keep.push_back(std::move(fr.payload));
    if (dec.vertex_count() < upto || (upto == f.n() && !dec.complete())) {
      const std::string& bytes = keep.back();
      dec.begin_chunk(fr.chunk, {reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
      const uint64_t want = upto - dec.vertex_count();
      dec.step(upto == f.n() ? SIZE_MAX : size_t(want));
    }
  }
}

int stream_checks(const std::string& host, const std::string& port, const std::string& id, const std::string& file) {
  const LodDataset ds = LodDataset::open(file);
  const LodFile& f = ds.file();
  const uint64_t n = ds.n(), m = ds.m();
  const std::string path = "/api/v1/datasets/" + id + "/stream";
  const ScalarMesh full = ds.mesh_at(n);
  std::printf("data set %s: n = %llu, m = %llu, %zu chunks\n", id.c_str(), (unsigned long long)n, (unsigned long long)m, f.chunk_count());

  {  // 1. Straight to the end: every chunk in order, decoded = mesh_at(n).
    auto c = connect(host, port, path);
    check(c != nullptr, "connect straight");
    StreamDecoder dec = ds.decoder();
    Received r = receive(*c, f, dec, n);
    check(r.hello.value("type", "") == "hello", "hello first");
    check(r.hello.value("n", 0ull) == n && r.hello.value("m", 0ull) == m, "hello has n and m");
    check(r.hello.value("chunk_count", 0ull) == f.chunk_count() && r.hello.contains("chunk_records") && r.hello.contains("metadata"),
          "hello has chunk_count, chunk_records, metadata");
    check(r.got_base, "straight: base sent");
    check(r.chunks.size() == f.chunk_count(), "straight: every chunk sent");
    for (size_t i = 0; i < r.chunks.size(); ++i) check(r.chunks[i] == i, "straight: chunks in order");
    check(dec.complete() && same_mesh(dec.mesh(), full), "straight stream decodes to mesh_at(n)");
    c->ws.close(websocket::close_code::normal);
  }
  // A target inside the second record chunk when there is one.
  const uint64_t cr = f.chunk(0).record_count;
  const uint64_t target = std::min<uint64_t>(n - 1, m + cr + cr / 2);
  {  // 2. Stopped at a target: the server stops after the chunk holding record target - m - 1.
    auto c = connect(host, port, path + "?vertices=" + std::to_string(target));
    StreamDecoder dec = ds.decoder();
    Received r = receive(*c, f, dec, target);
    check(!r.chunks.empty() && r.chunks.back() == f.chunk_of_record(target - m - 1), "target: last chunk holds record N-m-1");
    check(r.done.value("target_vertices", 0ull) == target, "done names the target");
    check(same_mesh(dec.mesh(), ds.mesh_at(target)), "stream stopped at a target decodes to mesh_at(N)");
    c->ws.close(websocket::close_code::normal);
  }
  {  // 3. Resumed: first connection to the end of chunk 0, second one from the next record.
    StreamDecoder dec = ds.decoder();
    auto c1 = connect(host, port, path + "?vertices=" + std::to_string(m + cr));
    Received r1 = receive(*c1, f, dec, m + cr);
    c1->ws.close(websocket::close_code::normal);
    const uint64_t k = r1.done.value("next_record", 0ull);
    check(k == cr && r1.chunks.size() == 1, "resume: first part ends after chunk 0");
    auto c2 = connect(host, port, path + "?from=" + std::to_string(k));
    Received r2 = receive(*c2, f, dec, n);
    check(!r2.got_base && r2.hello.value("base", true) == false, "resume: no base when from > 0");
    check(!r2.chunks.empty() && r2.chunks.front() == f.chunk_of_record(k), "resume: starts at the chunk holding record K");
    check(dec.complete() && same_mesh(dec.mesh(), full), "resumed stream equals the straight one");
    c2->ws.close(websocket::close_code::normal);
  }
  {  // 4. Client messages on one connection: target, pause, resume, from.
    auto c = connect(host, port, path + "?vertices=" + std::to_string(m));
    StreamDecoder dec = ds.decoder();
    Received r = receive(*c, f, dec, m);
    check(r.got_base && r.chunks.empty(), "target m: the base only, then done");
    c->ws.text(true);
    c->ws.write(net::buffer(json{{"target", {{"vertices", target}}}}.dump()));
    Received r2 = receive(*c, f, dec, target, false);
    check(!r2.chunks.empty() && r2.chunks.back() == f.chunk_of_record(target - m - 1), "message target: stops at the target's chunk");
    c->ws.write(net::buffer(std::string(R"({"type":"pause"})")));
    c->ws.write(net::buffer(json{{"target", {{"error", 0.0}}}}.dump()));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    check(c->ws.next_layer().available() == 0, "paused: nothing arrives");
    c->ws.write(net::buffer(std::string(R"({"type":"resume"})")));
    StreamDecoder dec_all = ds.decoder();
    (void)receive(*c, f, dec_all, m, false);
    c->ws.write(net::buffer(std::string(R"({"from":0})")));
    StreamDecoder dec_again = ds.decoder();
    Received r4 = receive(*c, f, dec_again, n, false);
    check(r4.chunks.size() == f.chunk_count() && dec_again.complete() && same_mesh(dec_again.mesh(), full),
          "from 0 re-sends every chunk; decodes to mesh_at(n)");
    c->ws.close(websocket::close_code::normal);
  }
  auto expect_close = [&](const std::string& what, const std::string& send, uint16_t code) {
    auto c = connect(host, port, path + "?vertices=" + std::to_string(m));
    StreamDecoder dec = ds.decoder();
    (void)receive(*c, f, dec, m);
    c->ws.text(true);
    c->ws.write(net::buffer(send));
    bool error_message = false;
    try {
      for (;;) {
        Msg msg = read(*c);
        if (msg.text && json::parse(msg.data).value("type", "") == "error") error_message = true;
      }
    } catch (const beast::system_error& e) {
      // For an oversize message Beast tears the connection down right after its close frame, so
      // the client may see a reset after reading 1009: the close code is what counts.
      check(e.code() == websocket::error::closed || code == 1009, what + ": closed by the server (" + e.code().message() + ")");
    }
    check(c->ws.reason().code == code, what + ": close code " + std::to_string(code) + " (got " + std::to_string(c->ws.reason().code) + ")");
    return error_message;
  };
  check(expect_close("bad message", "this is not JSON", 1008), "bad message: an error message before the close");
  (void)expect_close("unknown message", R"({"type":"rewind"})", 1008);
  (void)expect_close("target out of range", json{{"target", {{"vertices", n + 1}}}}.dump(), 1008);
  (void)expect_close("oversize message", std::string(8 * 1024, 'x'), 1009);  // the server's limit: 4 KiB

  // (Beast does not hand back the refusal's status; serve_test.sh checks 404 and 400 with curl.)
  check(connect(host, port, "/api/v1/datasets/nope/stream") == nullptr, "unknown data set: no upgrade");
  check(connect(host, port, path + "?vertices=1") == nullptr, "bad target query: no upgrade");
  std::printf("stream-checks: %d passed, %d failed\n", passes, failures);
  return failures == 0 ? 0 : 1;
}

int hold(const std::string& host, const std::string& port, const std::string& id) {
  http::status st{};
  auto c = connect(host, port, "/api/v1/datasets/" + id + "/stream?fraction=0", &st);  // the base, then idle
  if (!c) {
    std::printf("hold: cannot connect (HTTP %d)\n", int(st));
    return 2;
  }
  try {
    for (;;) {
      Msg m = read(*c);
      if (m.text && json::parse(m.data).value("type", "") == "done") {
        std::printf("hold: streaming, waiting for the server to close\n");
        std::fflush(stdout);
      }
    }
  } catch (const beast::system_error& e) {
    std::printf("hold: closed, code %d (%s)\n", int(c->ws.reason().code), e.code().message().c_str());
  }
  return c->ws.reason().code == websocket::close_code::going_away ? 0 : 1;
}

int slowloris(const std::string& host, const std::string& port, double max_seconds) {
  net::io_context ioc;
  tcp::socket s(ioc);
  tcp::resolver r(ioc);
  net::connect(s, r.resolve(host, port));
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  beast::error_code ec;
  net::write(s, net::buffer(std::string("GET /healthz HTTP/1.1\r\nHost: x\r\n")), ec);
  while (elapsed() < max_seconds + 5) {
    pollfd p{s.native_handle(), POLLIN, 0};
    if (::poll(&p, 1, 200) > 0) {
      char buf[512];
      const size_t got = s.read_some(net::buffer(buf), ec);
      if (ec || got == 0) break;  // closed by the server
      std::printf("slowloris: unexpected response: %.*s\n", int(got), buf);
      return 1;
    }
    net::write(s, net::buffer(std::string("X-Slow: 1\r\n")), ec);
    if (ec) break;
  }
  const double t = elapsed();
  std::printf("slowloris: connection cut after %.2f s\n", t);
  return t <= max_seconds ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "stream-checks" && argc == 6) return stream_checks(argv[2], argv[3], argv[4], argv[5]);
    if (cmd == "hold" && argc == 5) return hold(argv[2], argv[3], argv[4]);
    if (cmd == "slowloris" && argc == 5) return slowloris(argv[2], argv[3], std::atof(argv[4]));
    std::fprintf(stderr, "usage: serve_client stream-checks HOST PORT ID FILE.lod | hold HOST PORT ID | slowloris HOST PORT MAX_SECONDS\n");
    return 2;
  } catch (const std::exception& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
}
