// Request → response for everything but the WebSocket stream, with no sockets and no Beast: the
// Beast session (net.cpp) turns a parsed request into an HttpRequest, and writes the HttpResponse
// back. Unit tests drive it directly.
#pragma once
#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "catalog.hpp"
#include "mesh_cache.hpp"
#include "mesh_encode.hpp"
#include "metrics.hpp"

namespace lodglobe::serve {

struct HttpRequest {
  std::string method;  // "GET", "HEAD", ...
  std::string target;  // as received: path and query, percent-encoded
  std::string if_none_match, range, accept_encoding;
};

struct HttpResponse {
  int status = 200;
  std::string content_type;
  std::vector<std::pair<std::string, std::string>> headers;  // besides Content-Type/-Length
  // The body is a view into memory kept alive by `keep`: a string of ours, or the data set's
  // memory mapping (chunks and the base are sent from the mapping, never copied).
  std::shared_ptr<const void> keep;
  const char* data = nullptr;
  size_t size = 0;
  std::string route = "other";  // the metrics label
  bool close = false;           // close the connection after this response

  void set_body(std::string body, std::string type);
  std::string_view body() const { return {data, size}; }
  const std::string* header(std::string_view name) const;
};

// Every error body: {"error": short reason, "detail": what was wrong and what is valid}.
HttpResponse error_response(int status, std::string error, std::string detail);

// "bytes=a-b" / "bytes=a-" / "bytes=-n" against a body of `size` bytes. nullopt: no usable Range
// (absent, not bytes, several ranges: serve it whole); {1, 0}: unsatisfiable (416).
struct ByteRange {
  uint64_t first = 0, last = 0;  // inclusive
  bool unsatisfiable = false;
};
std::optional<ByteRange> parse_range(std::string_view header, uint64_t size);

// True when an If-None-Match value matches `etag` (weak comparison, "*" matches anything).
bool etag_matches(std::string_view if_none_match, std::string_view etag);

struct RouterConfig {
  std::optional<std::filesystem::path> web_root;
};

class Router {
 public:
  using Spawn = MeshCache::Spawn;
  Router(const Catalog& catalog, MeshCache& cache, Metrics& metrics, RouterConfig config, Spawn spawn)
      : catalog_(catalog), cache_(cache), metrics_(metrics), config_(std::move(config)), spawn_(std::move(spawn)) {}

  // Calls done exactly once: at once, or — for a /mesh that has to be computed — later, from the
  // thread that computed it.
  void handle(const HttpRequest& req, std::function<void(HttpResponse)> done) const;

  // For a WebSocket upgrade: the data set and connect-time query of /api/v1/datasets/{id}/stream,
  // or the error response to send instead of upgrading.
  struct StreamTarget {
    const Dataset* dataset = nullptr;
    std::vector<std::pair<std::string, std::string>> query;
  };
  std::variant<StreamTarget, HttpResponse> stream_target(const HttpRequest& req) const;

  const Catalog& catalog() const { return catalog_; }

  // Computes, on the calling thread, what compare mode asks for first: the data set's values at n
  // (/mesh?vertices=n&format=values, gzip as browsers accept it) into the /mesh cache, leaving the
  // decoder's keyframes on the way for every later /mesh. Returns the body's size, 0 if it was
  // cached already; throws DecodeCancelled once *cancel is set, or what mesh_at throws.
  size_t warm_values(const Dataset& d, const std::atomic<bool>& cancel) const;

 private:
  void mesh(const Dataset& d, const HttpRequest& req, const std::vector<std::pair<std::string, std::string>>& query,
            std::function<void(HttpResponse)> done) const;
  static std::string mesh_key(const Dataset& d, uint64_t n, const MeshFormatInfo& f, bool gz);
  MeshCache::Compute mesh_compute(const Dataset& d, uint64_t n, const MeshFormatInfo& f, bool gz,
                                  const std::atomic<bool>* cancel) const;
  HttpResponse piece(const Dataset& d, const HttpRequest& req, std::span<const uint8_t> bytes, std::string etag) const;
  HttpResponse static_file(const HttpRequest& req, const std::string& path) const;

  const Catalog& catalog_;
  MeshCache& cache_;
  Metrics& metrics_;
  RouterConfig config_;
  Spawn spawn_;
};

// Splits a target into its path and decoded query pairs; nullopt on a malformed escape.
struct SplitTarget {
  std::string path;  // still percent-encoded
  std::vector<std::pair<std::string, std::string>> query;
};
std::optional<SplitTarget> split_target(std::string_view target);

}  // namespace lodglobe::serve
