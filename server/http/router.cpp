#include "router.hpp"

#include <cstdio>
#include <fstream>
#include <future>
#include <iterator>

#include "gzip.hpp"
#include "mesh_encode.hpp"
#include "static_files.hpp"

namespace lodglobe::serve {

using nlohmann::json;
using Query = std::vector<std::pair<std::string, std::string>>;

void HttpResponse::set_body(std::string body, std::string type) {
  auto s = std::make_shared<const std::string>(std::move(body));
  data = s->data();
  size = s->size();
  keep = std::move(s);
  content_type = std::move(type);
}

const std::string* HttpResponse::header(std::string_view name) const {
  for (const auto& [k, v] : headers)
    if (k == name) return &v;
  return nullptr;
}

HttpResponse error_response(int status, std::string error, std::string detail) {
  HttpResponse r;
  r.status = status;
  r.set_body(json{{"error", std::move(error)}, {"detail", std::move(detail)}}.dump(-1, ' ', false, json::error_handler_t::replace),
             "application/json");
  return r;
}

std::optional<SplitTarget> split_target(std::string_view target) {
  SplitTarget out;
  const size_t q = target.find('?');
  out.path = std::string(target.substr(0, q));
  if (q == std::string_view::npos) return out;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    std::string_view item = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    std::string k(item.substr(0, eq)), v(eq == std::string_view::npos ? "" : item.substr(eq + 1));
    for (auto* s : {&k, &v})
      for (char& c : *s)
        if (c == '+') c = ' ';
    auto dk = percent_decode(k), dv = percent_decode(v);
    if (!dk || !dv) return std::nullopt;
    out.query.emplace_back(std::move(*dk), std::move(*dv));
  }
  return out;
}

std::optional<ByteRange> parse_range(std::string_view h, uint64_t size) {
  if (h.empty()) return std::nullopt;
  if (h.substr(0, 6) != "bytes=") return std::nullopt;
  std::string_view spec = h.substr(6);
  if (spec.find(',') != std::string_view::npos) return std::nullopt;  // several ranges: send it whole
  const size_t dash = spec.find('-');
  if (dash == std::string_view::npos) return std::nullopt;
  auto num = [](std::string_view s, uint64_t& v) {
    if (s.empty() || s.size() > 19) return false;
    v = 0;
    for (char c : s) {
      if (c < '0' || c > '9') return false;
      v = v * 10 + uint64_t(c - '0');
    }
    return true;
  };
  uint64_t a = 0, b = 0;
  const std::string_view sa = spec.substr(0, dash), sb = spec.substr(dash + 1);
  ByteRange r;
  if (sa.empty()) {  // suffix: the last b bytes
    if (!num(sb, b)) return std::nullopt;
    if (b == 0 || size == 0) return ByteRange{0, 0, true};
    r.first = b >= size ? 0 : size - b;
    r.last = size - 1;
    return r;
  }
  if (!num(sa, a)) return std::nullopt;
  if (sb.empty()) b = size ? size - 1 : 0;
  else if (!num(sb, b) || b < a) return std::nullopt;  // syntactically invalid: ignore the header
  if (a >= size) return ByteRange{0, 0, true};
  r.first = a;
  r.last = std::min(b, size - 1);
  return r;
}

bool etag_matches(std::string_view inm, std::string_view etag) {
  auto strip_weak = [](std::string_view s) { return s.substr(0, 2) == "W/" ? s.substr(2) : s; };
  const std::string_view want = strip_weak(etag);
  size_t i = 0;
  while (i < inm.size()) {
    size_t end = inm.find(',', i);
    if (end == std::string_view::npos) end = inm.size();
    std::string_view t = inm.substr(i, end - i);
    i = end + 1;
    while (!t.empty() && (t.front() == ' ' || t.front() == '\t')) t.remove_prefix(1);
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t')) t.remove_suffix(1);
    if (t == "*" || strip_weak(t) == want) return true;
  }
  return false;
}

namespace {

std::vector<std::string> segments(const std::string& path) {
  std::vector<std::string> out;
  size_t i = 1;
  while (i <= path.size()) {
    size_t end = path.find('/', i);
    if (end == std::string::npos) end = path.size();
    out.push_back(path.substr(i, end - i));
    i = end + 1;
  }
  while (!out.empty() && out.back().empty()) out.pop_back();  // "/api/v1/datasets/" = without the slash
  return out;
}

const std::string* find_param(const Query& q, std::string_view k) {
  for (const auto& [key, v] : q)
    if (key == k) return &v;
  return nullptr;
}

std::optional<HttpResponse> check_params(const Query& q, std::initializer_list<std::string_view> allowed) {
  for (const auto& [k, v] : q) {
    bool ok = false;
    std::string list;
    for (auto a : allowed) {
      ok = ok || a == k;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    if (!ok) return error_response(400, "bad parameter", "unknown parameter '" + k + "'; valid: " + (list.empty() ? "none" : list));
  }
  return std::nullopt;
}

std::string hex32(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "%08x", v);
  return b;
}

}  // namespace

void Router::handle(const HttpRequest& req, std::function<void(HttpResponse)> done) const {
  auto split = split_target(req.target);
  if (!split || split->path.empty() || split->path.front() != '/') {
    done(error_response(400, "bad request", "malformed request target"));
    return;
  }
  std::vector<std::string> seg;
  for (const std::string& s : segments(split->path)) {
    auto d = percent_decode(s);
    if (!d) {
      done(error_response(400, "bad request", "malformed percent-encoding in the path"));
      return;
    }
    seg.push_back(std::move(*d));
  }
  const bool api = !seg.empty() && seg[0] == "api";
  std::string route = "static";
  if (seg.size() == 1 && (seg[0] == "healthz" || seg[0] == "readyz" || seg[0] == "metrics")) route = seg[0];
  else if (api && seg.size() == 3 && seg[1] == "v1" && seg[2] == "datasets") route = "datasets";
  else if (api && seg.size() == 4 && seg[1] == "v1" && seg[2] == "datasets") route = "dataset";
  else if (api && seg.size() == 5 && seg[1] == "v1" && seg[2] == "datasets" &&
           (seg[4] == "mesh" || seg[4] == "base" || seg[4] == "stream"))
    route = seg[4];
  else if (api && seg.size() == 6 && seg[1] == "v1" && seg[2] == "datasets" && seg[4] == "chunks") route = "chunk";
  else if (api) route = "other";

  auto finish = [&](HttpResponse r) {
    r.route = route;
    done(std::move(r));
  };
  if (req.method != "GET" && req.method != "HEAD") {
    HttpResponse r = error_response(405, "method not allowed", "method " + req.method + " is not allowed; use GET or HEAD");
    r.headers.emplace_back("Allow", "GET, HEAD");
    finish(std::move(r));
    return;
  }
  if (route == "healthz") {
    HttpResponse r;
    r.set_body(R"({"status":"ok"})", "application/json");
    r.headers.emplace_back("Cache-Control", "no-store");
    return finish(std::move(r));
  }
  if (route == "readyz") {
    const bool ready = catalog_.ready() && !catalog_.all().empty();
    HttpResponse r;
    r.status = ready ? 200 : 503;
    r.set_body(json{{"status", ready ? "ready" : "not ready"},
                    {"datasets", catalog_.ready() ? catalog_.all().size() : 0},
                    {"failed", catalog_.ready() ? catalog_.failed() : 0},
                    {"loading", !catalog_.ready()}}
                   .dump(),
               "application/json");
    r.headers.emplace_back("Cache-Control", "no-store");
    return finish(std::move(r));
  }
  if (route == "metrics") {
    std::string text = metrics_.render();
    cache_.render_prometheus(text);
    catalog_.keyframes().render_prometheus(text);
    HttpResponse r;
    r.set_body(std::move(text), "text/plain; version=0.0.4; charset=utf-8");
    r.headers.emplace_back("Cache-Control", "no-store");
    return finish(std::move(r));
  }
  if (route == "other") return finish(error_response(404, "not found", "no API route " + split->path + "; see /api/v1/datasets"));
  if (route == "static") {
    if (!config_.web_root) {
      if (seg.empty()) {
        HttpResponse r;
        r.set_body(json{{"service", "lodglobe"}, {"datasets", "/api/v1/datasets"}, {"health", "/healthz"}}.dump(), "application/json");
        return finish(std::move(r));
      }
      return finish(error_response(404, "not found", "no such path " + split->path + " (no --web directory is served)"));
    }
    return finish(static_file(req, split->path));
  }

  // The data set routes.
  if (!catalog_.ready()) {
    HttpResponse r = error_response(503, "not ready", "the data sets are still loading; retry shortly");
    r.headers.emplace_back("Retry-After", "1");
    return finish(std::move(r));
  }
  if (route == "datasets") {
    if (auto bad = check_params(split->query, {})) return finish(std::move(*bad));
    HttpResponse r;
    r.set_body(catalog_.list_json(), "application/json");
    r.headers.emplace_back("Cache-Control", "no-cache");
    return finish(std::move(r));
  }
  const Dataset* d = catalog_.find(seg[3]);
  if (!d) {
    std::string ids;
    for (const auto& x : catalog_.all()) ids += (ids.empty() ? "" : ", ") + x->id;
    return finish(error_response(404, "unknown data set", "no data set '" + seg[3] + "'; served: " + (ids.empty() ? "none" : ids)));
  }
  if (route == "dataset") {
    if (auto bad = check_params(split->query, {})) return finish(std::move(*bad));
    HttpResponse r;
    r.data = d->detail_json.data();  // the Dataset's own string: the catalog outlives every session
    r.size = d->detail_json.size();
    r.content_type = "application/json";
    r.headers.emplace_back("ETag", "\"d-" + d->fingerprint + "\"");
    r.headers.emplace_back("Cache-Control", "no-cache");
    if (etag_matches(req.if_none_match, "\"d-" + d->fingerprint + "\"")) {
      r.status = 304;
      r.data = nullptr;
      r.size = 0;
    }
    return finish(std::move(r));
  }
  if (route == "stream")
    return finish(error_response(426, "upgrade required", "this is the WebSocket stream: connect with a WebSocket client"));
  if (route == "mesh") {
    // Possibly completed later, on a compute thread: own the continuation (finish refers to locals).
    mesh(*d, req, split->query, [route, done = std::move(done)](HttpResponse r) {
      r.route = route;
      done(std::move(r));
    });
    return;
  }
  // base and chunks: the immutable pieces. ?v=FINGERPRINT pins the version (the links carry it).
  if (auto bad = check_params(split->query, {"v"})) return finish(std::move(*bad));
  if (const std::string* v = find_param(split->query, "v"); v && *v != d->fingerprint)
    return finish(error_response(404, "not found", "version " + *v + " of '" + d->id + "' is not served; the current one is " + d->fingerprint));
  const LodFile& f = d->lod->file();
  if (route == "base")
    return finish(piece(*d, req, f.base_bytes(), "\"b-" + hex32(d->base_crc) + "-" + std::to_string(f.base_bytes().size()) + "\""));
  const std::string& is = seg[5];
  size_t i = 0;
  const bool digits = !is.empty() && is.size() < 10 && std::all_of(is.begin(), is.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (digits) i = size_t(std::stoull(is));
  if (!digits || i >= f.chunk_count())
    return finish(error_response(f.chunk_count() && digits ? 404 : 400, digits ? "not found" : "bad parameter",
                                 "chunk index must be an integer from 0 to " + std::to_string(f.chunk_count()) + " - 1; got '" + is + "'"));
  const ChunkInfo& c = f.chunk(i);
  finish(piece(*d, req, f.chunk_bytes(i), "\"c-" + hex32(c.crc32c) + "-" + std::to_string(c.size) + "\""));
}

HttpResponse Router::piece(const Dataset& d, const HttpRequest& req, std::span<const uint8_t> bytes, std::string etag) const {
  HttpResponse r;
  r.content_type = "application/octet-stream";
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "public, max-age=31536000, immutable");
  r.headers.emplace_back("Accept-Ranges", "bytes");
  if (etag_matches(req.if_none_match, etag)) {
    r.status = 304;
    return r;
  }
  r.keep = d.lod;  // the mapping lives as long as the LodDataset
  r.data = reinterpret_cast<const char*>(bytes.data());
  r.size = bytes.size();
  if (auto range = parse_range(req.range, bytes.size())) {
    if (range->unsatisfiable) {
      HttpResponse e = error_response(416, "range not satisfiable", "the piece has " + std::to_string(bytes.size()) + " bytes");
      e.headers.emplace_back("Content-Range", "bytes */" + std::to_string(bytes.size()));
      return e;
    }
    r.status = 206;
    r.data += range->first;
    r.size = size_t(range->last - range->first + 1);
    r.headers.emplace_back("Content-Range", "bytes " + std::to_string(range->first) + "-" + std::to_string(range->last) + "/" +
                                                std::to_string(bytes.size()));
  }
  return r;
}

std::string Router::mesh_key(const Dataset& d, uint64_t n, const MeshFormatInfo& f, bool gz) {
  return d.id + '\n' + std::to_string(n) + '\n' + f.name + (gz ? "\ngz" : "");
}

MeshCache::Compute Router::mesh_compute(const Dataset& d, uint64_t n, const MeshFormatInfo& f, bool gz,
                                        const std::atomic<bool>* cancel) const {
  return [lod = d.lod, n, f, gz, keyframes = &catalog_.keyframes(), id = d.id, cancel]() -> Blob {
    std::string body = encode_mesh_for_http(keyframes->mesh_at(id, *lod, n, cancel), f, lod->mask() ? &*lod->mask() : nullptr);
    if (gz) body = gzip_compress(body);
    return std::make_shared<const std::string>(std::move(body));
  };
}

size_t Router::warm_values(const Dataset& d, const std::atomic<bool>& cancel) const {
  const auto f = find_mesh_format("values");
  const uint64_t n = d.n();
  // Shared with the continuation: when a /mesh request is already computing the same key on the
  // compute pool, this call joins it and the continuation runs later, on that thread.
  auto result = std::make_shared<std::promise<size_t>>();
  std::future<size_t> bytes = result->get_future();
  const auto outcome = cache_.get(
      mesh_key(d, n, *f, f->compressible), mesh_compute(d, n, *f, f->compressible, &cancel),
      [result](Blob blob, std::exception_ptr error) {
        if (error) result->set_exception(error);
        else result->set_value(blob->size());
      },
      [](std::function<void()> run) { run(); });  // a computation of its own runs here, on this thread
  // A joined computation is waited for, but not past a shutdown (which may drop it unstarted).
  while (bytes.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready)
    if (cancel.load(std::memory_order_relaxed)) throw DecodeCancelled();
  const size_t size = bytes.get();  // rethrows the computation's exception
  return outcome == MeshCache::Outcome::hit ? 0 : size;
}

void Router::mesh(const Dataset& d, const HttpRequest& req, const Query& query, std::function<void(HttpResponse)> done) const {
  if (auto bad = check_params(query, {"vertices", "error", "fraction", "format"})) return done(std::move(*bad));
  const std::string* by = nullptr;
  std::string kind;
  for (const char* k : {"vertices", "error", "fraction"})
    if (const std::string* v = find_param(query, k)) {
      if (by) return done(error_response(400, "bad parameter", "give only one of vertices, error, fraction"));
      by = v;
      kind = k;
    }
  if (!by)
    return done(error_response(400, "bad parameter",
                               "give one of vertices=N (" + std::to_string(d.m()) + " to " + std::to_string(d.n()) +
                                   "), error=E (relative L2, >= 0) or fraction=F (0 to 1)"));
  uint64_t n = 0;
  try {
    n = resolve_vertices(d, kind, *by);
  } catch (const BadParameter& e) {
    return done(error_response(400, "bad parameter", e.detail));
  }
  const std::string* fmt_name = find_param(query, "format");
  const std::string name = fmt_name ? *fmt_name : "glb";
  const auto fmt = find_mesh_format(name);
  if (!fmt) return done(error_response(400, "bad parameter", "format must be one of " + mesh_format_names() + "; got '" + name + "'"));
  if (!fmt->available) return done(error_response(501, "not implemented", "format " + name + " is not available in this build"));
  const bool gz = fmt->compressible && accepts_gzip(req.accept_encoding);
  const std::string etag = "\"m-" + d.fingerprint + "-" + std::to_string(n) + "-" + fmt->name + (gz ? "-gz" : "") + "\"";
  HttpResponse head;
  head.content_type = fmt->content_type;
  head.headers.emplace_back("ETag", etag);
  head.headers.emplace_back("Cache-Control", "no-cache");  // deterministic, but the file may be replaced: revalidate
  head.headers.emplace_back("X-Lodglobe-Vertices", std::to_string(n));
  if (fmt->compressible) head.headers.emplace_back("Vary", "Accept-Encoding");
  if (gz) head.headers.emplace_back("Content-Encoding", "gzip");
  if (etag_matches(req.if_none_match, etag)) {
    head.status = 304;
    return done(std::move(head));
  }
  cache_.get(
      mesh_key(d, n, *fmt, gz), mesh_compute(d, n, *fmt, gz, nullptr),
      [head = std::move(head), done = std::move(done)](Blob blob, std::exception_ptr error) mutable {
        if (error) {
          try {
            std::rethrow_exception(error);
          } catch (const std::exception& e) {
            return done(error_response(500, "internal error", std::string("making the mesh failed: ") + e.what()));
          }
        }
        head.data = blob->data();
        head.size = blob->size();
        head.keep = std::move(blob);
        done(std::move(head));
      },
      spawn_);
}

HttpResponse Router::static_file(const HttpRequest& req, const std::string& path) const {
  const StaticLookup l = resolve_static(*config_.web_root, path);
  if (l.kind == StaticLookup::forbidden) return error_response(403, "forbidden", l.detail);
  if (l.kind == StaticLookup::not_found) return error_response(404, "not found", "no such file " + path);
  std::error_code ec;
  const auto size = std::filesystem::file_size(l.path, ec);
  const auto mtime = std::filesystem::last_write_time(l.path, ec).time_since_epoch().count();
  const std::string etag = "W/\"" + std::to_string(size) + "-" + std::to_string(mtime) + "\"";
  HttpResponse r;
  r.content_type = std::string(mime_type(l.path.filename().string()));
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  if (etag_matches(req.if_none_match, etag)) {
    r.status = 304;
    return r;
  }
  std::ifstream in(l.path, std::ios::binary);
  if (!in) return error_response(404, "not found", "cannot read " + path);
  r.set_body(std::string(std::istreambuf_iterator<char>(in), {}), r.content_type);
  return r;
}

std::variant<Router::StreamTarget, HttpResponse> Router::stream_target(const HttpRequest& req) const {
  auto split = split_target(req.target);
  if (!split) return error_response(400, "bad request", "malformed request target");
  std::vector<std::string> seg;
  for (const std::string& s : segments(split->path)) {
    auto dec = percent_decode(s);
    if (!dec) return error_response(400, "bad request", "malformed percent-encoding in the path");
    seg.push_back(std::move(*dec));
  }
  if (!(seg.size() == 5 && seg[0] == "api" && seg[1] == "v1" && seg[2] == "datasets" && seg[4] == "stream"))
    return error_response(404, "not found", "WebSocket upgrades are served at /api/v1/datasets/{id}/stream only");
  if (!catalog_.ready()) return error_response(503, "not ready", "the data sets are still loading; retry shortly");
  const Dataset* d = catalog_.find(seg[3]);
  if (!d) return error_response(404, "unknown data set", "no data set '" + seg[3] + "'");
  return StreamTarget{d, split->query};
}

}  // namespace lodglobe::serve
