// `lodglobe serve`'s network side: a listener and HTTP/WebSocket sessions on one io_context run
// by a thread pool (net.cpp, the only translation unit that includes Beast).
#pragma once
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace lodglobe::serve {

struct ServerConfig {
  std::filesystem::path data_dir;
  std::string host = "127.0.0.1";
  uint16_t port = 8080;                     // 0: any free port (printed on stdout)
  unsigned threads = 0;                     // 0: one per core
  std::optional<std::filesystem::path> web_dir;
  size_t cache_bytes = 256u << 20;
  size_t keyframe_bytes = 128u << 20;       // decoder keyframes for /mesh (keyframes.hpp)
  int decode_threads = 2;                   // 2: a /mesh decode alone in flight uses a second thread
  size_t max_connections = 1024;
  // --warm: once the data is loaded, each data set's values at n (what compare mode asks for
  // first) are decoded into the /mesh cache by a thread of the lowest CPU priority (stopped at
  // shutdown). Off by default: with the browser on the same machine (make demo) it took CPU from
  // the page's first seconds (server/README.md).
  bool warm_values = false;
  std::chrono::milliseconds request_timeout{10'000};   // whole request head, and each response write
  std::chrono::milliseconds keepalive_timeout{30'000}; // idle between requests on one connection
  std::chrono::milliseconds ws_idle_timeout{60'000};   // no frame from the client (pings are sent at half)
  std::chrono::milliseconds shutdown_timeout{5'000};   // SIGTERM → every WebSocket closed, or exit anyway
  size_t header_limit = 8 * 1024;
  size_t body_limit = 16 * 1024;
  size_t ws_message_limit = 4 * 1024;
};

// Serves until SIGTERM or SIGINT, then shuts down gracefully; returns the exit status (0).
int run_server(const ServerConfig& config);

}  // namespace lodglobe::serve
