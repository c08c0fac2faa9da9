// `lodglobe serve`: the command line and its environment variables → ServerConfig → run_server.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <thread>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "commands.hpp"
#include "http/server.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe::cli {

namespace {

struct ServeArgs {
  std::string data, listen = "127.0.0.1:8080", web;
  unsigned threads = 0;
  double cache_mb = 256, keyframe_mb = 128;
  int decode_threads = 2;
  long long max_connections = 1024;
  double request_timeout = 10, keepalive_timeout = 30, ws_idle_timeout = 60, shutdown_timeout = 5;
  long long header_limit = 8192, body_limit = 16384, ws_message_limit = 4096;
  bool warm = false;
};

std::chrono::milliseconds ms(double seconds, const char* flag) {
  if (!(seconds > 0) || seconds > 86400) throw InputError(std::string(flag) + " must be in (0, 86400] seconds");
  return std::chrono::milliseconds(std::llround(seconds * 1000));
}

namespace {
// A cold /mesh request allocates and frees tens of megabytes (the decoder's mesh, the result, the
// encoder's tables). glibc hands blocks that large back to the kernel on free and takes them again
// with fresh pages on the next request; on a virtual machine those page faults were as much as a
// third of the request (measured: 2.6x faster decoder set-up, 0.8 against 10 ms to copy out a
// 100k-vertex mesh). So blocks up to 32 MiB come from the heap, and the heap keeps up to 256 MiB
// of freed memory: the process's RSS stays near its peak instead of shrinking between requests.
// One arena per core rather than glibc's eight: a request's memory is then more often memory an
// earlier request already touched (the first cold request after a warm one took 0.26 s with the
// default, 0.12-0.18 s with this).
void keep_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  mallopt(M_ARENA_MAX, int(std::max(2u, std::thread::hardware_concurrency())));
#endif
}
}  // namespace

int run_serve(const ServeArgs& a) {
  keep_freed_memory();
  serve::ServerConfig c;
  if (a.data.empty()) throw InputError("--data DIR (or LODGLOBE_DATA) is required: the directory of .lod files to serve");
  if (!std::filesystem::is_directory(a.data)) throw InputError("--data " + a.data + " is not a directory");
  c.data_dir = a.data;
  // HOST:PORT, [V6]:PORT or :PORT (all interfaces).
  const size_t colon = a.listen.rfind(':');
  if (colon == std::string::npos) throw InputError("--listen must be HOST:PORT (got '" + a.listen + "')");
  std::string host = a.listen.substr(0, colon), port = a.listen.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end || p < 0 || p > 65535) throw InputError("--listen: port must be 0..65535 (got '" + port + "')");
  c.host = host.empty() ? "0.0.0.0" : host;
  c.port = uint16_t(p);
  c.threads = a.threads;
  if (!a.web.empty()) {
    if (!std::filesystem::is_directory(a.web)) throw InputError("--web " + a.web + " is not a directory");
    c.web_dir = a.web;
  }
  if (!(a.cache_mb >= 0) || a.cache_mb > 1e6) throw InputError("--cache-mb must be >= 0");
  c.cache_bytes = size_t(a.cache_mb * 1024 * 1024);
  if (!(a.keyframe_mb >= 0) || a.keyframe_mb > 1e6) throw InputError("--keyframe-mb must be >= 0");
  c.keyframe_bytes = size_t(a.keyframe_mb * 1024 * 1024);
  if (a.decode_threads != 1 && a.decode_threads != 2)
    throw InputError("--decode-threads " + std::to_string(a.decode_threads) + " is not supported: give 1 or 2");
  c.decode_threads = a.decode_threads;
  if (a.max_connections < 1) throw InputError("--max-connections must be >= 1");
  c.max_connections = size_t(a.max_connections);
  c.request_timeout = ms(a.request_timeout, "--request-timeout");
  c.keepalive_timeout = ms(a.keepalive_timeout, "--keepalive-timeout");
  c.ws_idle_timeout = ms(a.ws_idle_timeout, "--ws-idle-timeout");
  c.shutdown_timeout = ms(a.shutdown_timeout, "--shutdown-timeout");
  if (a.header_limit < 512 || a.body_limit < 0 || a.ws_message_limit < 64)
    throw InputError("limits: --header-limit >= 512, --body-limit >= 0, --ws-message-limit >= 64");
  c.header_limit = size_t(a.header_limit);
  c.body_limit = size_t(a.body_limit);
  c.ws_message_limit = size_t(a.ws_message_limit);
  c.warm_values = a.warm;
  return serve::run_server(c);
}

}  // namespace

Run add_serve(CLI::App& app) {
  auto a = std::make_shared<ServeArgs>();
  CLI::App* c = app.add_subcommand("serve", "Serve .lod files over HTTP and WebSocket (every flag also from LODGLOBE_<FLAG>)");
  // Flags win over the environment (CLI11 reads the variable only when the flag is absent).
  c->add_option("--data", a->data, "directory of .lod files; each is served as its file stem")->envname("LODGLOBE_DATA");
  c->add_option("--listen", a->listen, "HOST:PORT to listen on (port 0: any free port)")->envname("LODGLOBE_LISTEN");
  c->add_option("--threads", a->threads, "network threads and mesh threads, each (default: one per core)")->envname("LODGLOBE_THREADS");
  c->add_option("--web", a->web, "directory of static files served at / (the browser globe)")->envname("LODGLOBE_WEB");
  c->add_option("--cache-mb", a->cache_mb, "budget of the /mesh result cache in MiB (default 256)")->envname("LODGLOBE_CACHE_MB");
  c->add_option("--keyframe-mb", a->keyframe_mb,
                 "budget in MiB of the meshes kept at chunk boundaries, from which /mesh decodes (default 128; 0: from the base)")
      ->envname("LODGLOBE_KEYFRAME_MB");
  c->add_option("--decode-threads", a->decode_threads,
                 "2 (default): a /mesh decode that is the only one in flight synthesises its values on a second thread "
                 "(about 1.4x sooner); 1: every decode on one thread")
      ->envname("LODGLOBE_DECODE_THREADS");
  c->add_flag("--warm", a->warm,
              "decode each data set's full-resolution values in the background at start, at the lowest CPU priority, so "
              "that compare mode's first request is answered from the cache (without: it decodes them, seconds at level 8)")
      ->envname("LODGLOBE_WARM");
  c->add_option("--max-connections", a->max_connections, "open connections beyond this get 503 (default 1024)")
      ->envname("LODGLOBE_MAX_CONNECTIONS");
  c->add_option("--request-timeout", a->request_timeout, "seconds for a whole request head to arrive (default 10)")
      ->envname("LODGLOBE_REQUEST_TIMEOUT");
  c->add_option("--keepalive-timeout", a->keepalive_timeout, "seconds an idle keep-alive connection is kept (default 30)")
      ->envname("LODGLOBE_KEEPALIVE_TIMEOUT");
  c->add_option("--ws-idle-timeout", a->ws_idle_timeout, "seconds without a frame from a WebSocket client; pinged at half (default 60)")
      ->envname("LODGLOBE_WS_IDLE_TIMEOUT");
  c->add_option("--shutdown-timeout", a->shutdown_timeout, "seconds to close every stream after SIGTERM (default 5)")
      ->envname("LODGLOBE_SHUTDOWN_TIMEOUT");
  c->add_option("--header-limit", a->header_limit, "bytes of request line and headers (default 8192; over: 431)")
      ->envname("LODGLOBE_HEADER_LIMIT");
  c->add_option("--body-limit", a->body_limit, "bytes of request body (default 16384; over: 413)")->envname("LODGLOBE_BODY_LIMIT");
  c->add_option("--ws-message-limit", a->ws_message_limit, "bytes of one client WebSocket message (default 4096; over: close 1009)")
      ->envname("LODGLOBE_WS_MESSAGE_LIMIT");
  return [a] { return run_serve(*a); };
}

}  // namespace lodglobe::cli
