#include "metrics.hpp"

#include <cstdio>

namespace lodglobe::serve {

namespace {
std::string num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}
void scalar_line(std::string& out, const char* name, const char* type, const char* help, const std::string& v) {
  out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" + name + " " + v + "\n";
}
}  // namespace

void render_scalar(std::string& out, const char* name, const char* type, const char* help, double v) {
  scalar_line(out, name, type, help, num(v));
}
void render_scalar(std::string& out, const char* name, const char* type, const char* help, uint64_t v) {
  scalar_line(out, name, type, help, std::to_string(v));
}

void Histogram::observe(double seconds) {
  size_t i = 0;
  while (i < kBounds.size() && seconds > kBounds[i]) ++i;
  counts_[i]++;
  sum_ += seconds;
  count_++;
}

void Histogram::render(std::string& out, const std::string& name, const std::string& labels) const {
  const std::string sep = labels.empty() ? "" : labels + ",";
  uint64_t cum = 0;
  for (size_t i = 0; i < kBounds.size(); ++i) {
    cum += counts_[i];
    out += name + "_bucket{" + sep + "le=\"" + num(kBounds[i]) + "\"} " + std::to_string(cum) + "\n";
  }
  cum += counts_.back();
  out += name + "_bucket{" + sep + "le=\"+Inf\"} " + std::to_string(cum) + "\n";
  const std::string l = labels.empty() ? "" : "{" + labels + "}";
  out += name + "_sum" + l + " " + num(sum_) + "\n";
  out += name + "_count" + l + " " + std::to_string(count_) + "\n";
}

void Metrics::observe_request(std::string_view route, int status, double seconds, uint64_t bytes) {
  http_bytes_ += bytes;
  std::lock_guard lock(mu_);
  requests_[{std::string(route), status}]++;
  latency_[std::string(route)].observe(seconds);
}

void Metrics::ws_sent(uint64_t bytes, uint64_t records, uint64_t chunks) {
  ws_bytes_ += bytes;
  ws_records_ += records;
  ws_chunks_ += chunks;
}

void Metrics::ws_time_to_base(double seconds) {
  std::lock_guard lock(mu_);
  ws_time_to_base_.observe(seconds);
}

std::string Metrics::render() const {
  std::string out;
  {
    std::lock_guard lock(mu_);
    out += "# HELP lodglobe_http_requests_total HTTP requests by route and status.\n"
           "# TYPE lodglobe_http_requests_total counter\n";
    for (const auto& [k, v] : requests_)
      out += "lodglobe_http_requests_total{route=\"" + k.first + "\",status=\"" + std::to_string(k.second) + "\"} " +
             std::to_string(v) + "\n";
    out += "# HELP lodglobe_http_request_duration_seconds Time from a request's last byte read to its response written.\n"
           "# TYPE lodglobe_http_request_duration_seconds histogram\n";
    for (const auto& [route, h] : latency_) h.render(out, "lodglobe_http_request_duration_seconds", "route=\"" + route + "\"");
    out += "# HELP lodglobe_ws_time_to_base_seconds Time from the WebSocket upgrade to the base mesh written.\n"
           "# TYPE lodglobe_ws_time_to_base_seconds histogram\n";
    ws_time_to_base_.render(out, "lodglobe_ws_time_to_base_seconds", "");
  }
  render_scalar(out, "lodglobe_http_bytes_sent_total", "counter", "HTTP body bytes sent.", double(http_bytes_));
  render_scalar(out, "lodglobe_ws_sessions_open", "gauge", "Open WebSocket stream sessions.", double(ws_open_));
  render_scalar(out, "lodglobe_ws_sessions_total", "counter", "WebSocket stream sessions accepted.", double(ws_total_));
  render_scalar(out, "lodglobe_ws_bytes_sent_total", "counter", "WebSocket payload bytes sent (messages, headers included).", double(ws_bytes_));
  render_scalar(out, "lodglobe_ws_records_sent_total", "counter", "Vertex-split records sent over WebSocket.", double(ws_records_));
  render_scalar(out, "lodglobe_ws_chunks_sent_total", "counter", "Record batches (chunks) sent over WebSocket.", double(ws_chunks_));
  render_scalar(out, "lodglobe_connections_open", "gauge", "Open TCP connections (HTTP and WebSocket).", double(connections_open));
  render_scalar(out, "lodglobe_connections_rejected_total", "counter", "Connections answered 503 at --max-connections.", double(connections_rejected));
  render_scalar(out, "lodglobe_datasets_loaded", "gauge", "Data sets being served.", double(datasets_loaded));
  render_scalar(out, "lodglobe_datasets_failed", "gauge", "Files in --data that failed validation and are skipped.", double(datasets_failed));
  return out;
}

}  // namespace lodglobe::serve
