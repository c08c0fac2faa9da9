// Counters, gauges and histograms for /metrics, in the Prometheus text format (version 0.0.4).
// Written from every session's strand and read by /metrics: plain atomics for the scalars, one mutex
// for the labelled families (a map insert per new route/status pair, an increment otherwise).
#pragma once
#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

namespace lodglobe::serve {

// Appends one scalar metric with its HELP and TYPE lines (shared by every part that renders some).
void render_scalar(std::string& out, const char* name, const char* type, const char* help, double v);
void render_scalar(std::string& out, const char* name, const char* type, const char* help, uint64_t v);

class Histogram {
 public:
  // Upper bounds in seconds: 0.5 ms to 10 s covers a cached 304 to an uncached full-resolution mesh.
  static constexpr std::array<double, 14> kBounds = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                                     0.1,    0.25,  0.5,    1,     2.5,   5,     10};
  void observe(double seconds);
  // Appends the _bucket/_sum/_count lines of `name` with `labels` (e.g. `route="mesh"`, may be empty).
  void render(std::string& out, const std::string& name, const std::string& labels) const;

 private:
  std::array<uint64_t, kBounds.size() + 1> counts_{};  // last = +Inf only
  double sum_ = 0;
  uint64_t count_ = 0;
};

class Metrics {
 public:
  void observe_request(std::string_view route, int status, double seconds, uint64_t bytes);
  void ws_opened() { ws_open_++; ws_total_++; }
  void ws_closed() { ws_open_--; }
  void ws_sent(uint64_t bytes, uint64_t records, uint64_t chunks);
  void ws_time_to_base(double seconds);

  std::atomic<int64_t> connections_open{0};
  std::atomic<uint64_t> connections_rejected{0};  // 503 at --max-connections
  std::atomic<uint64_t> datasets_loaded{0}, datasets_failed{0};

  // The whole exposition (without the mesh cache's lines, which MeshCache renders itself).
  std::string render() const;

 private:
  mutable std::mutex mu_;
  std::map<std::pair<std::string, int>, uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
  Histogram ws_time_to_base_;
  std::atomic<uint64_t> http_bytes_{0}, ws_bytes_{0}, ws_records_{0}, ws_chunks_{0};
  std::atomic<int64_t> ws_open_{0};
  std::atomic<uint64_t> ws_total_{0};
};

}  // namespace lodglobe::serve
