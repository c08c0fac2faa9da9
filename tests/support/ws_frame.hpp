// The header of a WebSocket frame (RFC 6455, section 5.2), for the test and benchmark clients that
// read frames straight off a socket instead of through Beast.
#pragma once
#include <cstddef>
#include <cstdint>

namespace lodglobe::testing {

struct WsFrameHeader {
  uint8_t opcode = 0;  // 0 continuation, 1 text, 2 binary, 8 close, 9 ping, 10 pong
  bool fin = false, masked = false;
  size_t size = 0;     // bytes of the header itself (the masking key included)
  uint64_t payload = 0;
};

// How many bytes the header takes, from its second byte: 2, 4 or 10, plus 4 for a masking key.
inline size_t ws_frame_header_size(uint8_t second) {
  const uint8_t len7 = second & 0x7f;
  return (len7 < 126 ? 2 : len7 == 126 ? 4 : 10) + (second & 0x80 ? 4 : 0);
}

// p holds at least ws_frame_header_size(p[1]) bytes.
inline WsFrameHeader read_ws_frame_header(const uint8_t* p) {
  WsFrameHeader h;
  h.opcode = p[0] & 0x0f;
  h.fin = p[0] & 0x80;
  h.masked = p[1] & 0x80;
  h.size = ws_frame_header_size(p[1]);
  const size_t length_bytes = h.size - 2 - (h.masked ? 4 : 0);
  h.payload = p[1] & 0x7f;
  if (length_bytes > 0) {
    h.payload = 0;
    for (size_t k = 0; k < length_bytes; ++k) h.payload = h.payload << 8 | p[2 + k];
  }
  return h;
}

}  // namespace lodglobe::testing
