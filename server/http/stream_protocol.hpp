// The WebSocket stream protocol (server/README.md, "Streaming protocol"), without sockets: what the
// server sends next and what a client message changes. WebSocketSession (net.cpp) only pumps it:
// one message at a time, the next asked for only when the previous one is wholly in the kernel, so
// a session never holds more than one message (binary ones point into the memory mapping).
#pragma once
#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "catalog.hpp"

namespace lodglobe::serve {

// Binary message header, little endian, followed by the payload (server/README.md):
//   u8 type (1 base mesh, 2 record batch) | u8 version (2) | u16 header bytes (16, or 20 + 8k)
//   u32 first chunk index (0xffffffff for the base) | u32 first record | u32 record count (all k)
//   batch only: u32 k (chunks in the batch) | k x (u32 chunk bytes, u32 chunk records)
// A batch's payload is its k chunks back to back, as they lie in the file.
constexpr uint8_t kFrameBase = 1, kFrameRecords = 2, kFrameVersion = 2;
constexpr size_t kFrameHeaderBytes = 16;
constexpr uint32_t kNoChunk = 0xffffffffu;
// Batches grow: the first after the start (or after a `from`) holds at most 64 KiB, each next one
// twice as much, up to 1 MiB and 64 chunks (unless a single chunk is larger). Small first batches
// let a viewer show the first refinement early; large later ones amortize the per-message cost,
// which on loopback was most of the server's CPU: bench_serve at 64 clients, batches of at most
// 256 KiB (13 messages per level-8 stream) 0.40 ms of server CPU per MB, up to 1 MiB 0.27 ms. A
// client message (target, pause, from) takes effect from the next batch. A session holds only a
// batch's header however large the batch: the payload is a view of the mapping (net.cpp).
constexpr size_t kBatchMaxChunks = 64, kBatchFirstBytes = 64 * 1024, kBatchMaxBytes = 1024 * 1024;
constexpr size_t kBatchHeaderMax = kFrameHeaderBytes + 4 + 8 * kBatchMaxChunks;
// The byte limit of the batch with this index since the start or the last `from` (0, 1, ...).
constexpr size_t batch_byte_limit(size_t index) {
  return std::min(kBatchMaxBytes, kBatchFirstBytes << std::min<size_t>(index, 4));  // 64 KiB << 4 = 1 MiB
}

struct StreamStart {
  uint64_t target_vertices = 0;  // stop after the chunk holding record target - m - 1
  uint64_t from_record = 0;      // first chunk sent: the one holding this record
  bool send_base = true;
};

// A WebSocket frame header for an unmasked, final server frame (RFC 6455, 5.2): FIN, the opcode
// (text or binary), the length in 7, 16 or 64 bits (the shortest that holds it). Into `out` (at
// least kWebSocketFrameHeaderMax bytes); returns its size.
constexpr size_t kWebSocketFrameHeaderMax = 10;
size_t websocket_frame_header(uint8_t* out, bool binary, uint64_t length);
// The connect-time query: vertices=N | error=E | fraction=F (default: n), from=K (0 to records;
// the client already has the base and records before K, so the base is skipped unless base=1).
// Throws BadParameter.
StreamStart parse_stream_query(const Dataset& d, const std::vector<std::pair<std::string, std::string>>& query);

class StreamCursor {
 public:
  StreamCursor(const Dataset& d, StreamStart start);

  struct Message {
    bool binary = false;
    std::string text;                               // text messages
    std::array<uint8_t, kBatchHeaderMax> header{};  // binary: header_size bytes of header, then payload
    size_t header_size = 0;
    std::span<const uint8_t> payload;               // into the data set's mapping
    uint64_t records = 0, chunks = 0;
    bool base = false, done = false;
    size_t bytes() const { return binary ? header_size + payload.size() : text.size(); }
  };
  // The next message to send, or nullopt when there is nothing to send (paused, or done until the
  // client moves the target or resumes from elsewhere).
  std::optional<Message> next();

  // A text message from the client. nullopt: applied. Otherwise the reason it is refused (the
  // session sends an error message with it and closes with 1008 policy violation).
  std::optional<std::string> on_message(std::string_view text);

  uint64_t records_sent() const { return records_sent_; }
  uint64_t chunks_sent() const { return chunks_sent_; }
  uint64_t target_vertices() const { return target_; }

 private:
  void set_target(uint64_t vertices);
  void set_from(uint64_t record);

  const Dataset& d_;
  uint64_t target_ = 0;
  size_t next_chunk_ = 0, stop_chunk_ = 0;
  bool hello_sent_ = false, base_pending_ = true, paused_ = false, done_sent_ = false;
  uint64_t records_sent_ = 0, chunks_sent_ = 0;
  size_t batch_index_ = 0;  // batches since the start or the last `from` (their size grows)
};

}  // namespace lodglobe::serve
