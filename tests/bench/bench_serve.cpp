// bench_serve: `lodglobe serve` under load, with nginx serving the same pieces beside it.
//   bench_serve OUT_DIR --lodglobe PATH --lod FILE.lod [--clients 1,8,32,64] [--seconds S] [--no-nginx] [--streams-only]
// Starts the server (2 network threads) on the data set, then measures
//   - N concurrent WebSocket clients streaming the whole data set: clients/s, MB/s, records/s, MB per
//     server CPU-second ("per core"), p50/p99 time from connect to the base mesh received;
//   - /mesh requests/s on one keep-alive connection per client thread: cached (the same N every
//     time) and uncached (a new N every request, format ply);
//   - the pieces (base + every chunk) over HTTP keep-alive from lodglobe and from nginx (when
//     installed) serving the same bytes as static files, and wrk's figures when wrk is installed.
// Every lodglobe row also gives the server's CPU time (user + system) and its peak RSS during that
// row (VmHWM, reset before each row through /proc/PID/clear_refs).
// Prints a table and writes OUT_DIR/bench_serve.csv. Clients are threads of synchronous Beast
// clients: simple, and on 2 cores the server, not the client, is what is measured... mostly (the
// clients share the cores; the figures are for comparison between rows, not absolute capacity).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <thread>

#include "../support/ws_frame.hpp"
#include "lodglobe/lod_file.hpp"

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
extern char** environ;

namespace {

double secs(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(p * double(v.size() - 1) + 0.5))];
}

// CPU seconds (user + system) of a process, from /proc.
double cpu_seconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), {});
  const size_t close = s.rfind(')');
  std::istringstream in(s.substr(close + 2));
  std::string field;
  double ut = 0, st = 0;
  for (int i = 3; i <= 15 && in >> field; ++i) {
    if (i == 14) ut = std::stod(field);
    if (i == 15) st = std::stod(field);
  }
  return (ut + st) / double(sysconf(_SC_CLK_TCK));
}

// CPU seconds of nginx's workers: the master's children (the master itself does nothing in a run).
double children_cpu_seconds(pid_t master) {
  std::ifstream f("/proc/" + std::to_string(master) + "/task/" + std::to_string(master) + "/children");
  double s = 0;
  for (pid_t p; f >> p;) s += cpu_seconds(p);
  return s;
}

// CPU seconds of this process (all the client threads).
double own_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  auto sec = [](const timeval& t) { return double(t.tv_sec) + double(t.tv_usec) * 1e-6; };
  return sec(u.ru_utime) + sec(u.ru_stime);
}

// A row's wall time, its server's CPU and this process's (the clients'), summed over its slices.
struct Slices {
  double wall = 0, cpu = 0, client = 0;
  // Runs body(start time) and adds what it took.
  template <class ServerCpu, class Body>
  void run(ServerCpu server_cpu, Body body) {
    const double c0 = server_cpu(), k0 = own_cpu_seconds();
    const auto t0 = Clock::now();
    body(t0);
    wall += secs(t0, Clock::now());
    cpu += server_cpu() - c0;
    client += own_cpu_seconds() - k0;
  }
};

// A process's anonymous resident memory (RssAnon: its heap and stacks, not the mapped files) in KiB.
double anon_rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("RssAnon:", 0) == 0) return std::stod(line.substr(8));
  return 0;
}

// A process's peak resident set (VmHWM) in MiB, and its reset to the current RSS (clear_refs 5).
double peak_rss_mib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}
bool reset_peak_rss(pid_t pid) {
  std::ofstream f("/proc/" + std::to_string(pid) + "/clear_refs");
  f << "5";
  f.flush();
  return bool(f);
}

struct Process {
  pid_t pid = -1;
  int out = -1;
};
Process spawn(const std::vector<std::string>& args) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addclose(&fa, fds[0]);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Process p;
  if (posix_spawn(&p.pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) throw std::runtime_error("cannot start " + args[0]);
  posix_spawn_file_actions_destroy(&fa);
  close(fds[1]);
  p.out = fds[0];
  return p;
}
void stop(Process& p) {
  if (p.pid <= 0) return;
  kill(p.pid, SIGTERM);
  int st = 0;
  waitpid(p.pid, &st, 0);
  p.pid = -1;
}

struct WsResult {
  double to_base = 0, total = 0;
  uint64_t bytes = 0, records = 0;
  bool ok = false;
};

// A stream read as lean as the static-file client below: the upgrade done by hand on a plain
// socket, frames parsed in place and payloads dropped, so that the WebSocket rows measure the server
// and not a client's copies into message buffers. Counts payload bytes and the records named by each
// binary message's header (u32 at offset 12) into r; answers pings; returns at the "done" message
// (throws on a failure).
void stream_until_done(tcp::socket& s, const std::string& port, const std::string& target, WsResult& r,
                       Clock::time_point t0) {
  {
    s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), uint16_t(std::stoi(port))));
    const std::string upgrade = "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1:" + port +
                                "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
                                "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    net::write(s, net::buffer(upgrade));
    static thread_local std::vector<uint8_t> buf(1 << 20);
    size_t have = 0, pos = 0;
    auto fill = [&](size_t need) {  // buf[pos, pos + need) read in
      if (need > buf.size()) throw std::runtime_error("frame header or text message too large");
      if (pos + need > buf.size()) {
        std::memmove(buf.data(), buf.data() + pos, have - pos);
        have -= pos;
        pos = 0;
      }
      while (have - pos < need) have += s.read_some(net::buffer(buf.data() + have, buf.size() - have));
    };
    for (;;) {  // the 101 response
      const auto* b = reinterpret_cast<const char*>(buf.data());
      const std::string_view got(b, have);
      if (const size_t end = got.find("\r\n\r\n"); end != std::string_view::npos) {
        if (got.substr(0, 12) != "HTTP/1.1 101") throw std::runtime_error("upgrade refused");
        pos = end + 4;
        break;
      }
      fill(have - pos + 1);
    }
    for (bool done = false; !done;) {
      fill(2);
      fill(lodglobe::testing::ws_frame_header_size(buf[pos + 1]));
      const lodglobe::testing::WsFrameHeader h = lodglobe::testing::read_ws_frame_header(buf.data() + pos);
      const int op = h.opcode;
      const uint64_t len = h.payload;
      pos += h.size;
      // Look at what the protocol needs (a binary header, a small text or control message) and drop
      // the rest of the payload unread into the buffer.
      const size_t look = size_t(op == 2 ? std::min<uint64_t>(len, 16) : len);
      fill(look);
      const uint8_t* p = buf.data() + pos;
      if (op == 2) {
        if (r.to_base == 0) r.to_base = secs(t0, Clock::now());
        if (look >= 16) r.records += uint32_t(p[12]) | uint32_t(p[13]) << 8 | uint32_t(p[14]) << 16 | uint32_t(p[15]) << 24;
      } else if (op == 1) {
        done = std::string_view(reinterpret_cast<const char*>(p), look).find("\"done\"") != std::string_view::npos;
      } else if (op == 9 && look <= 125) {  // ping: pong with the same payload (masked with a zero key)
        std::vector<uint8_t> pong = {0x8a, uint8_t(0x80 | look), 0, 0, 0, 0};
        pong.insert(pong.end(), p, p + look);
        net::write(s, net::buffer(pong));
      } else if (op == 8) {
        throw std::runtime_error("closed by the server");
      }
      pos += look;
      uint64_t rest = len - look;
      const size_t buffered = size_t(std::min<uint64_t>(rest, have - pos));
      pos += buffered;
      rest -= buffered;
      if (rest > 0) {
        have = pos = 0;
        while (rest > 0) rest -= s.read_some(net::buffer(buf.data(), size_t(std::min<uint64_t>(rest, buf.size()))));
      }
      if (op == 1 || op == 2 || op == 0) r.bytes += len;
    }
  }
}

// One whole stream, ended with a close frame.
WsResult stream_once(const std::string& port, const std::string& target) {
  WsResult r;
  const auto t0 = Clock::now();
  try {
    static thread_local net::io_context ioc;  // one per client thread, as the HTTP clients have
    tcp::socket s(ioc);
    stream_until_done(s, port, target, r, t0);
    const uint8_t close[] = {0x88, 0x82, 0, 0, 0, 0, 0x03, 0xe8};  // 1000, masked with a zero key
    net::write(s, net::buffer(close));
    r.ok = true;
  } catch (const std::exception&) {
  }
  r.total = secs(t0, Clock::now());
  return r;
}

// One keep-alive connection issuing GETs for `seconds`; `next_target(i)` names request i.
struct HttpLoad {
  uint64_t requests = 0, bytes = 0, errors = 0;
  std::vector<double> latency;
};
// The loads of several client threads as one.
HttpLoad merge(const std::vector<HttpLoad>& loads) {
  HttpLoad all;
  for (const HttpLoad& l : loads) {
    all.requests += l.requests;
    all.bytes += l.bytes;
    all.errors += l.errors;
    all.latency.insert(all.latency.end(), l.latency.begin(), l.latency.end());
  }
  return all;
}
// fresh: a new connection for every request (Connection: close), as a WebSocket stream has.
HttpLoad http_loop(const std::string& port, double seconds, const std::function<std::string(uint64_t)>& next_target,
                   uint64_t max_requests = UINT64_MAX, bool fresh = false) {
  HttpLoad l;
  net::io_context ioc;
  tcp::socket s(ioc);
  const tcp::endpoint ep(net::ip::make_address("127.0.0.1"), uint16_t(std::stoi(port)));
  beast::error_code cec;
  s.connect(ep, cec);
  if (cec) {
    l.errors++;
    return l;
  }
  beast::flat_buffer b;
  const auto t0 = Clock::now();
  for (uint64_t i = 0; i < max_requests && secs(t0, Clock::now()) < seconds; ++i) {
    http::request<http::empty_body> req(http::verb::get, next_target(i), 11);
    req.set(http::field::host, "127.0.0.1");
    const auto r0 = Clock::now();
    if (fresh) {
      req.set(http::field::connection, "close");
      if (i > 0) {
        beast::error_code ignore;
        s.close(ignore);
        b.clear();
        s.connect(ep, cec);
        if (cec) {
          l.errors++;
          break;
        }
      }
    }
    // The head through Beast; the body straight off the socket into a scratch buffer and dropped,
    // as curl or wrk would: a client that collected megabytes into a string would measure its own
    // copying, not the server. Both servers send a Content-Length.
    http::response_parser<http::buffer_body> p;
    p.body_limit(uint64_t(1) << 32);
    beast::error_code ec;
    http::write(s, req, ec);
    if (!ec) http::read_header(s, b, p, ec);
    if (!ec && !p.is_done() && !p.content_length()) {
      l.errors++;  // chunked or close-delimited: not what either server sends
      break;
    }
    uint64_t remaining = ec || p.is_done() ? 0 : *p.content_length();
    const uint64_t buffered = std::min<uint64_t>(remaining, b.size());
    b.consume(size_t(buffered));
    remaining -= buffered;
    uint64_t body = buffered;
    static thread_local std::vector<char> sink(1 << 20);
    while (!ec && remaining > 0) {
      const size_t got = s.read_some(net::buffer(sink.data(), size_t(std::min<uint64_t>(remaining, sink.size()))), ec);
      remaining -= got;
      body += got;
    }
    if (ec) {
      l.errors++;
      break;
    }
    l.latency.push_back(secs(r0, Clock::now()));
    if (p.get().result_int() >= 400) l.errors++;
    l.requests++;
    l.bytes += body;
  }
  return l;
}

template <class F>
std::vector<std::invoke_result_t<F, int>> in_threads(int n, F f) {
  std::vector<std::invoke_result_t<F, int>> out(static_cast<size_t>(n));
  std::vector<std::thread> ts;
  for (int i = 0; i < n; ++i) ts.emplace_back([&, i] { out[size_t(i)] = f(i); });
  for (auto& t : ts) t.join();
  return out;
}

std::string read_line(int fd) {
  std::string s;
  char c;
  while (read(fd, &c, 1) == 1 && c != '\n') s += c;
  return s;
}

bool have(const char* prog) { return std::system((std::string("command -v ") + prog + " >/dev/null 2>&1").c_str()) == 0; }

}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = "build/bench", lodglobe, lod;
  std::vector<int> clients = {1, 8, 32, 64};
  double seconds = 3;
  bool nginx = true, streams_only = false, have_out_dir = false;
  auto usage = [] {
    std::fprintf(stderr, "usage: bench_serve OUT_DIR --lodglobe PATH --lod FILE.lod [--clients 1,8,32,64] [--seconds S] [--no-nginx] [--streams-only]\n"
                         "  --streams-only: the WebSocket and nginx stream rows only (no /mesh, pieces or wrk rows)\n");
    return 2;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--lodglobe") lodglobe = val();
    else if (a == "--lod") lod = val();
    else if (a == "--seconds") seconds = std::stod(val());
    else if (a == "--no-nginx") nginx = false;
    else if (a == "--streams-only") streams_only = true;
    else if (a == "--clients") {
      clients.clear();
      std::stringstream ss(val());
      for (std::string x; std::getline(ss, x, ',');) clients.push_back(std::stoi(x));
    } else if (!a.empty() && a[0] != '-' && !have_out_dir) {
      out_dir = a;
      have_out_dir = true;
    } else {
      std::fprintf(stderr, "bench_serve: unknown argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (lodglobe.empty() || lod.empty()) return usage();
  signal(SIGPIPE, SIG_IGN);
  setvbuf(stdout, nullptr, _IOLBF, 0);
  fs::create_directories(out_dir);
  const fs::path work = fs::absolute(fs::path(out_dir) / "bench_serve_work");  // nginx wants absolute paths
  fs::remove_all(work);
  fs::create_directories(work / "data");
  const std::string id = "bench";
  fs::copy_file(lod, work / "data" / "bench.lod");
  const lodglobe::LodFile file = lodglobe::LodFile::open(lod);
  std::printf("bench_serve: %s: n = %llu, m = %llu, %zu chunks, %.2f MB; server: --threads 2; %u cores\n", lod.c_str(),
              (unsigned long long)file.n(), (unsigned long long)file.m(), file.chunk_count(), double(file.bytes().size()) / 1e6,
              std::thread::hardware_concurrency());

  Process srv = spawn({lodglobe, "serve", "--data", (work / "data").string(), "--listen", "127.0.0.1:0", "--threads", "2",
                       "--max-connections", "4096", "--cache-mb", "512"});
  const std::string line = read_line(srv.out);
  const std::string port = line.substr(line.rfind(':') + 1, line.size() - line.rfind(':') - 2);
  for (int i = 0; i < 100; ++i) {  // wait for /readyz
    auto l = http_loop(port, 1, [](uint64_t) { return std::string("/readyz"); }, 1);
    if (l.errors == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  std::ofstream csv(fs::path(out_dir) / "bench_serve.csv");
  csv << "test,server,clients,seconds,count,per_second,mb_per_second,mb_per_cpu_second,p50_ms,p95_ms,p99_ms,errors,"
         "records_per_second,server_cpu_seconds,server_cpu_percent,server_peak_rss_mib\n";
  // Before each lodglobe row: its CPU time so far, and its peak RSS reset (the row reads both after).
  const bool hwm = reset_peak_rss(srv.pid);
  if (!hwm) std::printf("(cannot reset the server's peak RSS through /proc/%d/clear_refs: peak RSS is since start)\n", int(srv.pid));
  auto begin_row = [&] {
    reset_peak_rss(srv.pid);
    return cpu_seconds(srv.pid);
  };
  // records: WebSocket rows (0 elsewhere); cpu: the server's CPU seconds in the row (< 0: not
  // measured); client_cpu: this process's (< 0: not shown); peak RSS for lodglobe rows only.
  auto row = [&](const std::string& test, const std::string& server, int n, double wall, uint64_t count, uint64_t bytes,
                 double cpu, const std::vector<double>& lat, uint64_t errors, uint64_t records = 0, double client_cpu = -1) {
    const double p50 = percentile(lat, 0.5) * 1e3, p95 = percentile(lat, 0.95) * 1e3, p99 = percentile(lat, 0.99) * 1e3;
    const double mbs = double(bytes) / 1e6 / wall, mbcpu = cpu > 0 ? double(bytes) / 1e6 / cpu : 0;
    const bool ours = server == "lodglobe";
    const double rps = double(records) / wall, peak = ours ? peak_rss_mib(srv.pid) : 0;
    std::string extra;
    auto add = [&extra](const char* format, auto... args) {
      char b[64];
      std::snprintf(b, sizeof b, format, args...);
      extra += b;
    };
    if (records > 0) add("  %lld rec/s", std::llround(rps));
    if (cpu >= 0) add("  cpu %.1f s (%.0f%%)", cpu, 100 * cpu / wall);
    if (client_cpu >= 0) add("  client cpu %.1f s", client_cpu);
    if (ours) add("  peak RSS %.1f MiB", peak);
    std::printf("  %-22s %-8s %4d clients %8.0f /s %8.1f MB/s %8.1f MB/cpu-s  p50 %7.2f  p95 %7.2f  p99 %7.2f ms%s%s\n",
                test.c_str(), server.c_str(), n, double(count) / wall, mbs, mbcpu, p50, p95, p99, extra.c_str(),
                errors ? "  ERRORS" : "");
    csv << test << "," << server << "," << n << "," << wall << "," << count << "," << double(count) / wall << "," << mbs << ","
        << mbcpu << "," << p50 << "," << p95 << "," << p99 << "," << errors << ",";
    if (records > 0) csv << rps;
    csv << ",";
    if (cpu >= 0) csv << cpu << "," << 100 * cpu / wall << "," << peak;
    else csv << ",,";
    csv << "\n";
  };

  // The pieces as static files, for nginx; and the same pieces from lodglobe over HTTP.
  fs::create_directories(work / "www" / "bench" / "chunks");
  {
    std::ofstream(work / "www" / "bench" / "base", std::ios::binary)
        .write(reinterpret_cast<const char*>(file.base_bytes().data()), std::streamsize(file.base_bytes().size()));
    for (size_t i = 0; i < file.chunk_count(); ++i)
      std::ofstream(work / "www" / "bench" / "chunks" / std::to_string(i), std::ios::binary)
          .write(reinterpret_cast<const char*>(file.chunk_bytes(i).data()), std::streamsize(file.chunk_bytes(i).size()));
  }
  // The whole stream as one static file: the bytes a WebSocket client receives as payload (base,
  // every chunk), for nginx to serve side by side with the WebSocket rows.
  {
    std::ofstream whole(work / "www" / "bench" / "stream", std::ios::binary);
    whole.write(reinterpret_cast<const char*>(file.base_bytes().data()), std::streamsize(file.base_bytes().size()));
    for (size_t i = 0; i < file.chunk_count(); ++i)
      whole.write(reinterpret_cast<const char*>(file.chunk_bytes(i).data()), std::streamsize(file.chunk_bytes(i).size()));
  }
  const size_t pieces = file.chunk_count() + 1;
  auto piece_target = [&](const std::string& prefix) {
    return [prefix, pieces](uint64_t i) { return i % pieces == 0 ? prefix + "/base" : prefix + "/chunks/" + std::to_string(i % pieces - 1); };
  };
  Process ngx;
  std::string nport;
  if (nginx && have("nginx")) {
    nport = "18731";
    const fs::path conf = work / "nginx.conf";
    std::ofstream(conf) << "daemon off; worker_processes 2; pid " << (work / "nginx.pid").string() << "; error_log "
                        << (work / "nginx.err").string() << ";\nevents { worker_connections 4096; }\nhttp { access_log off; "
                        << "client_body_temp_path " << work.string() << "; proxy_temp_path " << work.string()
                        << "; fastcgi_temp_path " << work.string() << "; uwsgi_temp_path " << work.string() << "; scgi_temp_path "
                        << work.string() << "; sendfile on; keepalive_requests 1000000;\n  server { listen 127.0.0.1:" << nport
                        << "; root " << (work / "www").string() << "; location / { add_header Cache-Control \"public, max-age=31536000, immutable\"; } } }\n";
    ngx = spawn({"/usr/sbin/nginx", "-c", conf.string(), "-p", work.string()});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    if (http_loop(nport, 1, [](uint64_t) { return std::string("/bench/base"); }, 1).errors) {
      std::ifstream err(work / "nginx.err");
      std::printf("\n(nginx did not start: %s)\n", std::string((std::istreambuf_iterator<char>(err)), {}).c_str());
      stop(ngx);
    }
  } else {
    std::printf("\n(nginx not installed or --no-nginx: apt-get install nginx-light for the side-by-side rows)\n");
  }

  // Memory per idle WebSocket session, first (the heap is smallest now, so little of what the
  // sessions take comes from memory an earlier row freed): K sessions that took the hello and the
  // base (?fraction=0: the stream is done at the base) and stay open, the server's anonymous memory
  // before and after. Target <= 64 KiB per session.
  {
    rlimit nofile{};
    getrlimit(RLIMIT_NOFILE, &nofile);
    const int k = int(std::min<rlim_t>(500, nofile.rlim_cur > 200 ? nofile.rlim_cur - 100 : 100));
    net::io_context ioc;
    std::vector<tcp::socket> idle;
    const double before = anon_rss_kib(srv.pid);
    int failed = 0;
    for (int i = 0; i < k; ++i) {
      WsResult r;
      idle.emplace_back(ioc);
      try {
        stream_until_done(idle.back(), port, "/api/v1/datasets/" + id + "/stream?fraction=0", r, Clock::now());
      } catch (const std::exception&) {
        failed++;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // every session has settled
    const double after = anon_rss_kib(srv.pid);
    const double per = (after - before) / double(k - failed);
    std::printf("\nIdle WebSocket sessions: %d open, each after the hello and the base (?fraction=0)%s\n"
                "  idle_ws_sessions       lodglobe %4d sessions  server anonymous memory %.0f -> %.0f KiB: %.1f KiB per session"
                " (target <= 64 KiB)\n",
                k - failed, failed ? "  ERRORS" : "", k - failed, before, after, per);
    std::ofstream(fs::path(out_dir) / "bench_serve_idle.csv")
        << "sessions,failed,server_anon_kib_before,server_anon_kib_after,kib_per_session\n"
        << k - failed << "," << failed << "," << before << "," << after << "," << per << "\n";
    for (auto& s : idle) {
      beast::error_code ec;
      s.close(ec);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }

  std::printf("\nWebSocket: N clients at once, each streaming the whole data set (hello, base, every chunk, done) again and again\n"
              "for %.0f s; /s = streams completed per second, rec/s = records received per second (all clients), p = time from\n"
              "connect to the base mesh; cpu = the server's CPU time in the run (%% of one core), peak RSS = its VmHWM in the run\n",
              seconds);
  // Rounds alternate (lodglobe, nginx on fresh connections, nginx keep-alive, lodglobe, ...), each
  // seconds / rounds long, and the rows add them up: on a shared VM the machine's speed drifts by
  // tens of per cent over a minute, and interleaved slices put every server under the same drift.
  const int rounds = ngx.pid > 0 ? 3 : 1;
  auto lodglobe_cpu = [&] { return cpu_seconds(srv.pid); };
  auto nginx_cpu = [&] { return children_cpu_seconds(ngx.pid); };
  for (int n : clients) {
    Slices ws;
    uint64_t bytes = 0, errors = 0, streams = 0, records = 0;
    std::vector<double> to_base;
    Slices ng[2];  // [0] a new connection per request, [1] keep-alive
    HttpLoad ng_load[2];
    reset_peak_rss(srv.pid);
    const double slice = seconds / rounds;
    for (int round = 0; round < rounds; ++round) {
      ws.run(lodglobe_cpu, [&](Clock::time_point t0) {
        // Each client streams again and again until the slice has passed (at least once).
        auto rs = in_threads(n, [&](int) {
          std::vector<WsResult> mine;
          do mine.push_back(stream_once(port, "/api/v1/datasets/" + id + "/stream"));
          while (secs(t0, Clock::now()) < slice);
          return mine;
        });
        for (auto& mine : rs)
          for (auto& r : mine) {
            bytes += r.bytes;
            records += r.records;
            errors += !r.ok;
            streams++;
            to_base.push_back(r.to_base);
          }
      });
      // The same bytes from nginx as one static file, to the same number of HTTP clients: each
      // request on a new connection (as each WebSocket stream is: the like-for-like peer), and again
      // and again on one keep-alive connection per client (whose receive buffer the kernel has long
      // grown to the whole file, so each response is one sendfile); p = time to the whole file.
      for (int k = 0; k < 2 && ngx.pid > 0; ++k)
        ng[k].run(nginx_cpu, [&](Clock::time_point) {
          auto ls = in_threads(n, [&](int) {
            return http_loop(nport, slice, [](uint64_t) { return std::string("/bench/stream"); }, UINT64_MAX, k == 0);
          });
          ng_load[k] = merge({ng_load[k], merge(ls)});
        });
    }
    row("ws_stream", "lodglobe", n, ws.wall, streams, bytes, ws.cpu, to_base, errors, records, ws.client);
    auto ms_per_mb = [](double cpu_s, uint64_t b) { return 1e3 * cpu_s / (double(b) / 1e6); };
    for (int k = 0; k < 2 && ngx.pid > 0; ++k) {
      const Slices& g = ng[k];
      const HttpLoad& all = ng_load[k];
      row(k == 0 ? "static_stream" : "static_stream_keepalive", "nginx", n, g.wall, all.requests, all.bytes, g.cpu, all.latency,
          all.errors, 0, g.client);
      const double ratio = (double(bytes) / ws.wall) / (double(all.bytes) / g.wall);
      std::printf("  %-22s %.2f x nginx's MB/s with %d clients%s; CPU per MB: server %.2f vs %.2f ms, client %.2f vs %.2f ms\n",
                  k == 0 ? "ws_stream / nginx" : "  (keep-alive)", ratio, n, k == 0 ? " (target >= 0.8)" : "",
                  ms_per_mb(ws.cpu, bytes), ms_per_mb(g.cpu, all.bytes), ms_per_mb(ws.client, bytes), ms_per_mb(g.client, all.bytes));
    }
  }

  auto finish = [&] {
    stop(ngx);
    stop(srv);
    fs::remove_all(work);
    std::printf("\nbench_serve: CSV in %s\n", (fs::path(out_dir) / "bench_serve.csv").string().c_str());
    return 0;
  };
  if (streams_only) return finish();

  // /mesh at 100,000 vertices (or the nearest count the data set has), glb (the default format).
  // Warm: the same request again and again after it was computed once (a cache hit: the bytes are
  // sent from memory). Cold: vertex counts never asked before, one after another, each made from
  // the base by the decoder.
  const uint64_t m = file.m(), nn = file.n();
  const uint64_t mesh_v = std::clamp<uint64_t>(100000, m, nn);
  const std::string warm_target = "/api/v1/datasets/" + id + "/mesh?vertices=" + std::to_string(mesh_v);
  // 32 cold requests (8 before): with 8, p95 was the slowest single request.
  constexpr int kColdCounts = 32;
  std::printf("\n/mesh?vertices=%llu (glb) on keep-alive connections: warm for %.0f s, cold for %d distinct vertex counts\n",
              (unsigned long long)mesh_v, seconds, kColdCounts);
  (void)http_loop(port, 120, [&](uint64_t) { return warm_target; }, 1);  // computed once, before the clock
  for (int n : {1, 4}) {
    const double c0 = begin_row();
    const auto t0 = Clock::now();
    auto ls = in_threads(n, [&](int) { return http_loop(port, seconds, [&](uint64_t) { return warm_target; }); });
    const double wall = secs(t0, Clock::now()), cpu = cpu_seconds(srv.pid) - c0;
    const HttpLoad all = merge(ls);
    row("mesh_100k_warm", "lodglobe", n, wall, all.requests, all.bytes, cpu, all.latency, all.errors);
  }
  {
    const double c0 = begin_row();
    const auto t0 = Clock::now();
    const uint64_t below = std::min<uint64_t>(mesh_v - m, 2 * kColdCounts);
    const HttpLoad all = http_loop(port, 1e9, [&](uint64_t i) {
      // mesh_v - 1, mesh_v - 3, ... (never the warm one); above it when the data set is smaller.
      const uint64_t v = below >= 2 * kColdCounts ? mesh_v - 1 - 2 * i % below : std::min(nn, mesh_v + 1 + i);
      return "/api/v1/datasets/" + id + "/mesh?vertices=" + std::to_string(v);
    }, kColdCounts);
    const double wall = secs(t0, Clock::now()), cpu = cpu_seconds(srv.pid) - c0;
    row("mesh_100k_cold", "lodglobe", 1, wall, all.requests, all.bytes, cpu, all.latency, all.errors);
  }
  std::printf("  (targets: warm p99 <= 10 ms, cold p95 <= 150 ms)\n");

  std::printf("\nThe pieces (base + %zu chunks, in turn) over HTTP keep-alive for %.0f s\n", file.chunk_count(), seconds);
  for (int n : {1, 8}) {
    for (const std::string server : {"lodglobe", "nginx"}) {
      if (server == "nginx" && ngx.pid <= 0) continue;
      const std::string p = server == "nginx" ? nport : port;
      const std::string prefix = server == "nginx" ? "/bench" : "/api/v1/datasets/" + id;
      auto server_cpu = [&] { return server == "nginx" ? nginx_cpu() : lodglobe_cpu(); };
      if (server == "lodglobe") begin_row();
      const double c0 = server_cpu();
      const auto t0 = Clock::now();
      auto ls = in_threads(n, [&](int) { return http_loop(p, seconds, piece_target(prefix)); });
      const double wall = secs(t0, Clock::now()), cpu = server_cpu() - c0;
      const HttpLoad all = merge(ls);
      row("http_pieces", server, n, wall, all.requests, all.bytes, cpu, all.latency, all.errors);
    }
  }
  if (have("wrk")) {
    std::printf("\nwrk -t2 -c32 -d%.0fs (an external load generator; its own summary lines)\n", seconds);
    auto wrk = [&](const std::string& label, const std::string& url) {
      const std::string cmd = "wrk -t2 -c32 -d" + std::to_string(int(seconds)) + "s '" + url + "' 2>&1 | grep -E 'Requests/sec|Transfer/sec|Latency'";
      std::printf("  %s  %s\n", label.c_str(), url.c_str());
      std::fflush(stdout);
      if (std::system(cmd.c_str()) != 0) std::printf("  (wrk failed)\n");
    };
    wrk("lodglobe /mesh warm  ", "http://127.0.0.1:" + port + warm_target);
    wrk("lodglobe chunk 0    ", "http://127.0.0.1:" + port + "/api/v1/datasets/" + id + "/chunks/0");
    if (ngx.pid > 0) wrk("nginx chunk 0       ", "http://127.0.0.1:" + nport + "/bench/chunks/0");
  }
  return finish();
}
