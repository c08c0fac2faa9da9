// A WebSocket (and raw TCP) client for the `lodglobe serve` tests, synchronous Beast.
//   serve_client stream-checks HOST PORT ID FILE.lod   the stream protocol end to end (see below)
//   serve_client hold HOST PORT ID                     open a stream, wait for the server to close it;
//                                                      exit 0 when it closes with 1001 (going away)
//   serve_client slowloris HOST PORT MAX_SECONDS       drip a request head; exit 0 when the server
//                                                      cuts the connection within MAX_SECONDS
//   serve_client stream HOST PORT ID FILE.lod          one normal client: the whole stream, decoded and
//                                                      compared with mesh_at(n)
//   serve_client slow-readers HOST PORT ID FILE.lod COUNT TRICKLE GO_FILE
//                                                      COUNT streams that read nothing (TRICKLE of them
//                                                      a few hundred bytes a second) until GO_FILE
//                                                      exists, then read everything; exit 0 when each
//                                                      got the complete stream, byte for byte (see
//                                                      slow_readers below)
// stream-checks decodes what arrives with the codec's StreamDecoder and compares it with
// LodDataset::mesh_at on the same file: a straight stream to the end, a stream stopped at a
// target, one resumed from the middle on a second connection, the client messages (target,
// pause/resume, from), and the refusals (bad message → 1008, oversize → 1009, bad query → 400).
#include <fcntl.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "../support/ws_frame.hpp"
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

// One chunk of a record batch.
struct Piece {
  uint32_t chunk = 0, first = 0, count = 0;
  std::string payload;
};
struct Frame {
  uint8_t type = 0;
  uint32_t chunk = 0, first = 0, count = 0;  // the header's: batch = first chunk, first record, all its records
  std::string payload;                       // everything after the header
  std::vector<Piece> chunks;                 // a batch's chunks, which tile the payload
};
// Protocol 2 (server/README.md): the base with a 16-byte header; a batch with 20 + 8k bytes: k, then
// each chunk's size and record count. Throws when the header does not describe the payload exactly.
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
  if (s[1] != 2) throw std::runtime_error("unexpected frame header version");
  if (header > s.size()) throw std::runtime_error("header size beyond the message");
  f.chunk = u32(4);
  f.first = u32(8);
  f.count = u32(12);
  f.payload = s.substr(header);
  if (f.type == 1) {
    if (header != 16) throw std::runtime_error("base header is not 16 bytes");
    return f;
  }
  if (header < 20) throw std::runtime_error("batch header shorter than 20 bytes");
  const uint32_t k = u32(16);
  if (k == 0 || header != 20 + 8 * size_t(k)) throw std::runtime_error("batch header size is not 20 + 8k");
  size_t at = 0;
  uint32_t record = f.first, records = 0;
  for (uint32_t i = 0; i < k; ++i) {
    Piece p;
    p.chunk = f.chunk + i;
    p.first = record;
    p.count = u32(24 + 8 * size_t(i));
    const size_t size = u32(20 + 8 * size_t(i));
    if (at + size > f.payload.size()) throw std::runtime_error("batch chunk sizes exceed the payload");
    p.payload = f.payload.substr(at, size);
    at += size;
    record += p.count;
    records += p.count;
    f.chunks.push_back(std::move(p));
  }
  if (at != f.payload.size() || records != f.count) throw std::runtime_error("batch chunks do not tile the payload or add up to its record count");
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
  std::vector<size_t> batch_chunks, batch_bytes;  // per record batch: its chunks and payload bytes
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
    r.batch_chunks.push_back(fr.chunks.size());
    r.batch_bytes.push_back(fr.payload.size());
    for (Piece& p : fr.chunks) {
      check(p.chunk < f.chunk_count(), "chunk index in range");
      if (p.chunk >= f.chunk_count()) return r;
      const ChunkInfo& ci = f.chunk(p.chunk);
      check(p.first == ci.first_record && p.count == ci.record_count, "batch header matches the chunk index");
      check(same_bytes(p.payload, f.chunk_bytes(p.chunk)), "chunk " + std::to_string(p.chunk) + " bytes equal the file's");
      r.chunks.push_back(p.chunk);
      keep.push_back(std::move(p.payload));
      if (dec.vertex_count() < upto || (upto == f.n() && !dec.complete())) {
        const std::string& bytes = keep.back();
        dec.begin_chunk(p.chunk, {reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()});
        const uint64_t want = upto - dec.vertex_count();
        dec.step(upto == f.n() ? SIZE_MAX : size_t(want));
      }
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
    // Batches: several chunks per message when they fit; batch j at most min(64 KiB * 2^j, 1 MiB)
    // and 64 chunks unless a single chunk is larger (server/README.md).
    bool bounded = true, batched = false, grown = false;
    for (size_t i = 0; i < r.batch_bytes.size(); ++i) {
      const size_t limit = std::min<size_t>(size_t(1) << 20, size_t(64 * 1024) << std::min<size_t>(i, 4));
      bounded = bounded && (r.batch_bytes[i] <= limit || r.batch_chunks[i] == 1) && r.batch_chunks[i] <= 64;
      batched = batched || r.batch_chunks[i] > 1;
      grown = grown || r.batch_bytes[i] > 64 * 1024;
    }
    check(bounded, "straight: batch j at most min(64 KiB * 2^j, 1 MiB) and 64 chunks (or one chunk)");
    check(batched || f.chunk_count() < 2 || f.chunk_bytes(0).size() + f.chunk_bytes(1).size() > 64 * 1024,
          "straight: consecutive chunks share a batch");
    check(grown || f.bytes().size() < 512 * 1024, "straight: later batches are larger than the first");
    if (!r.batch_bytes.empty()) check(r.batch_bytes[0] <= 64 * 1024 || r.batch_chunks[0] == 1, "straight: the first batch is at most 64 KiB");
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

// One normal client beside the slow ones: the whole stream, decoded and compared with mesh_at(n).
int stream_whole(const std::string& host, const std::string& port, const std::string& id, const std::string& file) {
  const LodDataset ds = LodDataset::open(file);
  const LodFile& f = ds.file();
  const auto t0 = std::chrono::steady_clock::now();
  auto c = connect(host, port, "/api/v1/datasets/" + id + "/stream");
  if (!c) {
    std::printf("FAIL: stream: no upgrade\n");
    return 1;
  }
  StreamDecoder dec = ds.decoder();
  Received r = receive(*c, f, dec, ds.n());
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  c->ws.close(websocket::close_code::normal);
  check(r.got_base && r.chunks.size() == f.chunk_count(), "stream: the base and every chunk");
  check(dec.complete() && same_mesh(dec.mesh(), ds.mesh_at(ds.n())), "stream: decodes to mesh_at(n)");
  std::printf("stream: %zu chunks received and decoded (%llu vertices) in %.2f s; %d passed, %d failed\n", r.chunks.size(),
              (unsigned long long)dec.vertex_count(), t, passes, failures);
  return failures == 0 ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------
// Slow readers, on raw sockets so that the test decides exactly when, and how much, is read (a
// Beast client reads ahead into its own buffer). Before it connects, each socket gets
//   - SO_RCVBUF 4 KiB: its TCP window closes after a few KiB unread;
//   - TCP_MAXSEG 1460 (Ethernet's MSS): Linux sizes the *server's* kernel send buffer from the
//     peer's MSS (tcp_sndbuf_expand: 2 x the initial window x the memory per segment), which on
//     loopback (MSS ~64 KiB) comes to megabytes: the whole 1.26 MB test stream fits; with 1460 it
//     is ~64 KiB, as for a client across a real network.
// So the kernels hold ~70 KiB of each stream, and the rest can only wait in the server process (a
// server that buffered) or not be made yet (backpressure). The server's frames are parsed here
// (RFC 6455: unmasked, possibly fragmented); pings are answered.

constexpr int kSlowRcvbuf = 4096, kSlowMss = 1460, kTrickleBytes = 256;  // trickle: 256 B every 100 ms
constexpr int kStalledPings = 3;  // each trickling stream pings this often while stalled

void send_all(int fd, const std::string& bytes) {
  size_t at = 0;
  while (at < bytes.size()) {
    const ssize_t w = ::send(fd, bytes.data() + at, bytes.size() - at, MSG_NOSIGNAL);
    if (w > 0) {
      at += size_t(w);
      continue;
    }
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, 10000) > 0) continue;
    }
    throw std::runtime_error(std::string("send: ") + std::strerror(errno));
  }
}

// A small client frame (masked, as RFC 6455 requires of clients): a control frame or a short text
// message (payload <= 125).
void send_frame(int fd, uint8_t opcode, const std::string& payload) {
  const uint8_t key[4] = {0x5a, 0x17, 0xc3, 0x81};
  std::string f;
  f += char(0x80 | opcode);
  f += char(0x80 | std::min<size_t>(payload.size(), 125));
  f.append(reinterpret_cast<const char*>(key), 4);
  for (size_t i = 0; i < payload.size() && i < 125; ++i) f += char(uint8_t(payload[i]) ^ key[i % 4]);
  send_all(fd, f);
}

int connect_slow(const std::string& host, const std::string& port, const std::string& target) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error(std::string("socket: ") + std::strerror(errno));
  const int rcvbuf = kSlowRcvbuf, mss = kSlowMss;
  if (::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf) != 0 || ::setsockopt(fd, IPPROTO_TCP, TCP_MAXSEG, &mss, sizeof mss) != 0)
    throw std::runtime_error(std::string("setsockopt: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(uint16_t(std::stoi(port)));
  if (::inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) throw std::runtime_error("not an IPv4 address: " + host);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error(std::string("connect: ") + std::strerror(errno));
  send_all(fd, "GET " + target + " HTTP/1.1\r\nHost: " + host + ":" + port +
                   "\r\nConnection: Upgrade\r\nUpgrade: websocket\r\nSec-WebSocket-Version: 13\r\n"
                   "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n");
  std::string head;  // the response head, a byte at a time: nothing after it is taken off the socket
  while (head.size() < 4 || head.compare(head.size() - 4, 4, "\r\n\r\n") != 0) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 20000) <= 0) throw std::runtime_error("no handshake response within 20 s");
    char ch;
    if (::recv(fd, &ch, 1, 0) != 1) throw std::runtime_error("connection closed during the handshake");
    head += ch;
    if (head.size() > 16384) throw std::runtime_error("handshake response too long");
  }
  if (head.rfind("HTTP/1.1 101", 0) != 0) throw std::runtime_error("no upgrade: " + head.substr(0, head.find('\r')));
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  return fd;
}

// One slow stream: frames parsed as bytes arrive, every message checked against the file.
struct SlowStream {
  int fd = -1;
  bool keep = false;             // keep the chunks' payloads (the stream that is decoded)
  std::string buf;               // received, not yet a whole frame
  std::string msg;               // the message being assembled from frames
  bool msg_text = false, in_msg = false;
  uint64_t received = 0;         // socket bytes read
  uint64_t binary_bytes = 0;     // binary message payloads (after the protocol's header)
  bool hello = false, base = false, done = false, closed = false;
  size_t next_chunk = 0;
  uint64_t records = 0;
  json done_msg;
  std::vector<std::string> kept;
  int pings = 0;                 // sent while stalled (trickling streams), payloads "0", "1", ...
  int pongs = 0;                 // answered, in order
  bool retarget = false;         // asks for the base only while stalled: ends early, at a frame boundary
  std::string error;             // the first thing found wrong
  bool finished() const { return done || closed || !error.empty(); }
  void fail(const std::string& why) {
    if (error.empty()) error = why;
  }
};

void slow_message(SlowStream& s, const LodFile& f) {
  if (s.msg_text) {
    const json j = json::parse(s.msg, nullptr, false);
    const std::string type = j.is_object() ? j.value("type", "") : "";
    if (!s.hello) {
      if (type != "hello") return s.fail("first message is not hello: " + s.msg.substr(0, 80));
      if (j.value("n", 0ull) != f.n() || j.value("m", 0ull) != f.m() || j.value("chunk_count", 0ull) != f.chunk_count())
        return s.fail("hello: n, m or chunk_count differ from the file's");
      s.hello = true;
    } else if (type == "done" && !s.done) {
      s.done = true;
      s.done_msg = j;
    } else {
      s.fail("unexpected text message: " + s.msg.substr(0, 80));
    }
    return;
  }
  if (!s.hello || s.done) return s.fail("binary message before hello or after done");
  Frame fr;
  try {
    fr = parse_frame(s.msg);
  } catch (const std::exception& e) {
    return s.fail(e.what());
  }
  s.binary_bytes += fr.payload.size();
  if (fr.type == 1) {
    if (s.base || s.next_chunk != 0) return s.fail("base mesh twice or after a chunk");
    if (fr.chunk != 0xffffffffu || !same_bytes(fr.payload, f.base_bytes())) return s.fail("base message differs from the file's base");
    s.base = true;
    return;
  }
  if (fr.type != 2 || !s.base) return s.fail("record batch before the base, or unknown message type");
  for (Piece& p : fr.chunks) {
    if (p.chunk != s.next_chunk || p.chunk >= f.chunk_count())
      return s.fail("chunk " + std::to_string(p.chunk) + " where " + std::to_string(s.next_chunk) + " was due");
    const ChunkInfo& ci = f.chunk(p.chunk);
    if (p.first != ci.first_record || p.count != ci.record_count) return s.fail("chunk " + std::to_string(p.chunk) + ": header differs from the index");
    if (!same_bytes(p.payload, f.chunk_bytes(p.chunk))) return s.fail("chunk " + std::to_string(p.chunk) + ": bytes differ from the file's");
    s.records += p.count;
    s.next_chunk++;
    if (s.keep) s.kept.push_back(std::move(p.payload));
  }
}

// Takes the whole frames off s.buf.
void slow_parse(SlowStream& s, const LodFile& f) {
  size_t at = 0;
  while (s.error.empty() && !s.closed) {
    const size_t avail = s.buf.size() - at;
    if (avail < 2) break;
    const auto* bytes = reinterpret_cast<const uint8_t*>(s.buf.data() + at);
    if (avail < testing::ws_frame_header_size(bytes[1])) break;
    const testing::WsFrameHeader h = testing::read_ws_frame_header(bytes);
    if (h.masked) {
      s.fail("masked frame from the server");
      break;
    }
    const size_t head = h.size;
    const uint64_t len = h.payload;
    if (avail < head + len) break;
    const uint8_t op = h.opcode;
    const bool fin = h.fin;
    const char* payload = s.buf.data() + at + head;
    at += head + size_t(len);
    if (op == 0x9) {  // ping
      send_frame(s.fd, 0xA, std::string(payload, size_t(len)));
      continue;
    }
    if (op == 0xA) {  // pong: the answers to our pings, in order
      if (std::string(payload, size_t(len)) != std::to_string(s.pongs)) {
        s.fail("pong " + std::to_string(s.pongs) + " carries '" + std::string(payload, size_t(len)) + "'");
        break;
      }
      s.pongs++;
      continue;
    }
    if (op == 0x8) {          // close
      s.closed = true;
      if (!s.done) s.fail("closed by the server before done");
      break;
    }
    if (op == 0x1 || op == 0x2) {
      if (s.in_msg) {
        s.fail("a new message inside a fragmented one");
        break;
      }
      s.msg.assign(payload, size_t(len));
      s.msg_text = op == 0x1;
      s.in_msg = true;
    } else if (op == 0x0 && s.in_msg) {
      s.msg.append(payload, size_t(len));
    } else {
      s.fail("unexpected frame opcode " + std::to_string(op));
      break;
    }
    if (fin) {
      s.in_msg = false;
      slow_message(s, f);
    }
  }
  s.buf.erase(0, at);
}

// Reads what the socket has, at most `limit` bytes; returns false at end of stream.
bool slow_read(SlowStream& s, const LodFile& f, size_t limit) {
  char tmp[65536];
  size_t total = 0;
  while (total < limit) {
    const ssize_t got = ::recv(s.fd, tmp, std::min(sizeof tmp, limit - total), 0);
    if (got > 0) {
      s.buf.append(tmp, size_t(got));
      s.received += uint64_t(got);
      total += size_t(got);
      continue;
    }
    if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    slow_parse(s, f);
    if (!s.done) s.fail(got == 0 ? "connection closed before done" : std::string("recv: ") + std::strerror(errno));
    s.closed = true;
    return false;
  }
  slow_parse(s, f);
  return true;
}

// COUNT slow streams of the whole data set. Streams 0..TRICKLE-1 read 256 bytes every 100 ms, the
// others nothing, until GO_FILE exists (the test measures the server meanwhile); then every stream
// is read to its end, and must be the straight stream byte for byte: hello, the base, every chunk
// in order equal to the file's bytes, the record counts adding up to n - m, done naming n. Stream 0
// is also decoded (all n vertices).
int slow_readers(const std::string& host, const std::string& port, const std::string& id, const std::string& file, int count,
                 int trickle, const std::string& go_file) {
  using Steady = std::chrono::steady_clock;
  auto since = [](Steady::time_point t) { return std::chrono::duration<double>(Steady::now() - t).count(); };
  const LodDataset ds = LodDataset::open(file);
  const LodFile& f = ds.file();
  // The payloads (the message headers' few bytes apart, which depend on how chunks are batched).
  uint64_t stream_bytes = f.base_bytes().size();
  for (size_t i = 0; i < f.chunk_count(); ++i) stream_bytes += f.chunk_bytes(i).size();
  std::printf("slow-readers: stream-bytes %llu (base and %zu chunks, without the message headers)\n", (unsigned long long)stream_bytes, f.chunk_count());

  std::vector<SlowStream> ss(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    ss[size_t(i)].fd = connect_slow(host, port, "/api/v1/datasets/" + id + "/stream");
    ss[size_t(i)].keep = i == 0;
  }
  // The first stream that reads nothing asks, once the server has begun its stream, to stop at the
  // base: the frames already in the kernel must still arrive whole, then done.
  if (count > trickle) {
    SlowStream& r = ss[size_t(trickle)];
    r.retarget = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    send_frame(r.fd, 0x1, json{{"target", {{"vertices", f.m()}}}}.dump());
  }
  std::printf("slow-readers: stalled %d streams open (SO_RCVBUF %d, MSS %d), %d of them reading %d B every 100 ms; waiting for %s\n",
              count, kSlowRcvbuf, kSlowMss, trickle, kTrickleBytes, go_file.c_str());
  std::fflush(stdout);

  const auto t_wait = Steady::now();
  while (!std::filesystem::exists(go_file)) {
    if (since(t_wait) > 600) {
      std::printf("FAIL: slow-readers: %s did not appear within 600 s\n", go_file.c_str());
      return 1;
    }
    for (int i = 0; i < trickle && i < count; ++i) {
      SlowStream& t = ss[size_t(i)];
      // A few pings while the server's frame is part-written: its pongs must wait for that frame
      // (and come between whole frames), or the frames after them would not parse.
      if (t.pings < kStalledPings) send_frame(t.fd, 0x9, std::to_string(t.pings++));
      (void)slow_read(t, f, kTrickleBytes);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  uint64_t max_trickle = 0, max_still = 0;
  for (int i = 0; i < count; ++i) {
    uint64_t& most = i < trickle ? max_trickle : max_still;
    most = std::max(most, ss[size_t(i)].received);
  }
  std::printf("slow-readers: go after %.1f s; received so far at most %llu B (trickling), %llu B (reading nothing: the "
              "handshake only)\n",
              since(t_wait), (unsigned long long)max_trickle, (unsigned long long)max_still);
  std::fflush(stdout);

  const auto t_read = Steady::now();
  for (;;) {
    std::vector<pollfd> fds;
    std::vector<SlowStream*> who;
    for (SlowStream& s : ss)
      if (!s.finished()) {
        fds.push_back({s.fd, POLLIN, 0});
        who.push_back(&s);
      }
    if (fds.empty()) break;
    if (since(t_read) > 300) {
      std::printf("FAIL: slow-readers: %zu streams not finished 300 s after go\n", fds.size());
      return 1;
    }
    if (::poll(fds.data(), fds.size(), 500) < 0 && errno != EINTR) throw std::runtime_error("poll failed");
    for (size_t k = 0; k < fds.size(); ++k)
      if (fds[k].revents) (void)slow_read(*who[k], f, SIZE_MAX);
  }
  const double read_s = since(t_read);

  int complete = 0;
  for (int i = 0; i < count; ++i) {
    SlowStream& s = ss[size_t(i)];
    if (s.error.empty() && s.retarget) {
      // Stopped where the server was when the message came: whole frames, then done saying so.
      if (!s.done) s.fail("retargeted: no done");
      else if (s.next_chunk >= f.chunk_count()) s.fail("retargeted: every chunk arrived (the message was not applied)");
      else if (s.done_msg.value("records_sent", ~0ull) != s.records || s.done_msg.value("next_chunk", ~0ull) != s.next_chunk)
        s.fail("retargeted: done does not match what arrived: " + s.done_msg.dump());
      else std::printf("slow-readers: the retargeted stream stopped after %zu chunks (%llu records), whole\n", s.next_chunk,
                       (unsigned long long)s.records);
    } else if (s.error.empty()) {
      if (s.next_chunk != f.chunk_count() || s.records != f.record_count()) s.fail("not every chunk or record arrived");
      else if (s.binary_bytes != stream_bytes) s.fail("binary bytes " + std::to_string(s.binary_bytes) + " != " + std::to_string(stream_bytes));
      else if (s.done_msg.value("records_sent", 0ull) != f.record_count() || s.done_msg.value("vertices", 0ull) != f.n())
        s.fail("done does not name n vertices and every record: " + s.done_msg.dump());
    }
    if (s.error.empty()) complete++;
    else std::printf("FAIL: slow stream %d: %s\n", i, s.error.c_str());
    if (!s.closed) {
      try {
        send_frame(s.fd, 0x8, std::string("\x03\xe8", 2));  // close 1000
      } catch (const std::exception&) {
      }
    }
    ::close(s.fd);
  }
  check(complete == count, std::to_string(complete) + " of " + std::to_string(count) + " slow streams complete and byte for byte");
  int answered = 0;
  for (int i = 0; i < trickle && i < count; ++i) answered += ss[size_t(i)].pongs == ss[size_t(i)].pings ? 1 : 0;
  check(answered == std::min(trickle, count), std::to_string(answered) + " of " + std::to_string(std::min(trickle, count)) +
                                                  " trickling streams got a pong for each of their " + std::to_string(kStalledPings) +
                                                  " pings before done, between whole frames");

  uint64_t decoded = 0;
  if (ss[0].error.empty()) {  // decode what stream 0 received
    StreamDecoder dec = ds.decoder();
    for (size_t i = 0; i < ss[0].kept.size(); ++i) {
      dec.begin_chunk(i, {reinterpret_cast<const uint8_t*>(ss[0].kept[i].data()), ss[0].kept[i].size()});
      dec.step(SIZE_MAX);
    }
    decoded = dec.vertex_count();
    check(dec.complete() && decoded == f.n(), "slow stream 0 decodes to all n vertices");
  }
  std::printf("slow-readers: %d of %d streams complete, each %llu records and %llu binary bytes, identical to the file; read in "
              "%.2f s after go; stream 0 decoded to %llu of n = %llu vertices; %d passed, %d failed\n",
              complete, count, (unsigned long long)f.record_count(), (unsigned long long)stream_bytes, read_s,
              (unsigned long long)decoded, (unsigned long long)f.n(), passes, failures);
  return failures == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "stream-checks" && argc == 6) return stream_checks(argv[2], argv[3], argv[4], argv[5]);
    if (cmd == "hold" && argc == 5) return hold(argv[2], argv[3], argv[4]);
    if (cmd == "slowloris" && argc == 5) return slowloris(argv[2], argv[3], std::atof(argv[4]));
    if (cmd == "stream" && argc == 6) return stream_whole(argv[2], argv[3], argv[4], argv[5]);
    if (cmd == "slow-readers" && argc == 9)
      return slow_readers(argv[2], argv[3], argv[4], argv[5], std::atoi(argv[6]), std::atoi(argv[7]), argv[8]);
    std::fprintf(stderr,
                 "usage: serve_client stream-checks HOST PORT ID FILE.lod | hold HOST PORT ID | slowloris HOST PORT MAX_SECONDS\n"
                 "       | stream HOST PORT ID FILE.lod | slow-readers HOST PORT ID FILE.lod COUNT TRICKLE GO_FILE\n");
    return 2;
  } catch (const std::exception& e) {
    std::printf("FAIL: %s\n", e.what());
    return 1;
  }
}
