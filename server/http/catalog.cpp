#include "catalog.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "log.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe::serve {

namespace fs = std::filesystem;
using nlohmann::json;

FileHandle::~FileHandle() {
  if (fd >= 0) ::close(fd);
}

namespace {

// `path` opened before LodDataset::open maps it: when the path names the same inode, of the mapped
// size, before and after, the descriptor reads the mapped bytes (files are replaced by rename,
// write_file_atomically, so a new version is a new inode). Otherwise null: the mapping is copied.
std::shared_ptr<const FileHandle> same_file(std::shared_ptr<const FileHandle> opened, const std::string& path, size_t size) {
  struct stat a {}, b {};
  if (!opened || ::fstat(opened->fd, &a) != 0 || ::stat(path.c_str(), &b) != 0) return nullptr;
  if (a.st_dev != b.st_dev || a.st_ino != b.st_ino || !S_ISREG(a.st_mode) || size_t(a.st_size) != size) return nullptr;
  return opened;
}

std::string hex32(uint32_t v) {
  char b[16];
  std::snprintf(b, sizeof b, "%08x", v);
  return b;
}

std::shared_ptr<Dataset> describe(const std::string& id, const std::string& path, std::shared_ptr<const LodDataset> lod) {
  auto d = std::make_shared<Dataset>();
  d->id = id;
  d->path = path;
  d->lod = std::move(lod);
  const LodFile& f = d->lod->file();
  // Identity of the bytes without hashing them all again: LodFile has checked every CRC already,
  // so a digest of those CRCs (and the sizes) changes whenever any byte of the stream does.
  d->base_crc = crc32c(f.base_bytes().data(), f.base_bytes().size());
  std::vector<uint32_t> words = {d->base_crc, uint32_t(f.n()), uint32_t(f.m()), uint32_t(f.chunk_count())};
  for (size_t i = 0; i < f.chunk_count(); ++i) {
    words.push_back(f.chunk(i).crc32c);
    words.push_back(f.chunk(i).size);
  }
  const std::string meta = f.metadata().dump();
  uint32_t digest = crc32c(words.data(), words.size() * sizeof(uint32_t));
  digest = crc32c(meta.data(), meta.size(), digest);
  d->fingerprint = hex32(digest) + hex32(uint32_t(f.bytes().size()));
  for (size_t i = 0; i < f.chunk_count(); ++i) d->chunk_records = std::max<uint64_t>(d->chunk_records, f.chunk(i).record_count);

  const std::string base = "/api/v1/datasets/" + id;
  json chunks = json::array();
  for (size_t i = 0; i < f.chunk_count(); ++i) {
    const ChunkInfo& c = f.chunk(i);
    chunks.push_back({{"index", i}, {"first_record", c.first_record}, {"record_count", c.record_count}, {"bytes", c.size}});
  }
  d->summary = {{"id", id},
                {"name", f.metadata().value("name", id)},
                {"n", f.n()},
                {"m", f.m()},
                {"records", f.record_count()},
                {"chunk_count", f.chunk_count()},
                {"chunk_records", d->chunk_records},
                {"bytes", f.bytes().size()},
                {"fingerprint", d->fingerprint},
                {"links",
                 {{"self", base}, {"mesh", base + "/mesh"}, {"base", base + "/base?v=" + d->fingerprint}, {"chunks", base + "/chunks/{i}?v=" + d->fingerprint},
                  {"stream", base + "/stream"}}}};
  json detail = d->summary;
  detail["base_bytes"] = f.base_bytes().size();
  detail["error_curve"] = f.metadata().value("error_curve", json::array());  // [{vertices, relative_l2}]
  detail["metadata"] = f.metadata();
  detail["fingerprint"] = d->fingerprint;
  detail["chunks"] = chunks;
  d->detail_json = detail.dump();
  const json hello = {{"type", "hello"},
              {"protocol", 2},
              {"dataset", id},
              {"n", f.n()},
              {"m", f.m()},
              {"records", f.record_count()},
              {"chunk_count", f.chunk_count()},
              {"chunk_records", d->chunk_records},
              {"base_bytes", f.base_bytes().size()},
              {"metadata", f.metadata()}};
  d->hello_head = hello.dump();
  d->hello_head.pop_back();  // the closing brace: StreamCursor appends the session's fields
  return d;
}

template <class T>
bool parse_number(std::string_view s, T& out) {
  if (s.empty() || s.size() > 40) return false;
  const std::string str(s);
  char* end = nullptr;
  errno = 0;
  if constexpr (std::is_floating_point_v<T>) {
    out = T(std::strtod(str.c_str(), &end));
    if (!std::isfinite(double(out))) return false;
  } else {
    if (!std::all_of(str.begin(), str.end(), [](char c) { return c >= '0' && c <= '9'; })) return false;
    out = T(std::strtoull(str.c_str(), &end, 10));
  }
  return errno == 0 && end == str.c_str() + str.size();
}

}  // namespace

uint64_t resolve_vertices(const Dataset& d, std::string_view kind, double value) {
  const uint64_t n = d.n(), m = d.m();
  const std::string range = std::to_string(m) + " (base) to " + std::to_string(n) + " (full)";
  if (!std::isfinite(value)) throw BadParameter{std::string(kind) + " must be a finite number"};
  if (kind == "vertices") {
    if (value < double(m) || value > double(n) || value != std::floor(value))
      throw BadParameter{"vertices must be an integer from " + range};
    return uint64_t(value);
  }
  if (kind == "error") {
    if (value < 0) throw BadParameter{"error (relative L2) must be >= 0"};
    return std::clamp<uint64_t>(d.lod->vertices_for_error(value), m, n);
  }
  if (kind == "fraction") {
    if (!(value >= 0 && value <= 1)) throw BadParameter{"fraction must be in [0, 1]"};
    return std::max<uint64_t>(m, uint64_t(std::llround(value * double(n))));
  }
  throw BadParameter{"unknown target '" + std::string(kind) + "'; valid: vertices, error, fraction"};
}

uint64_t resolve_vertices(const Dataset& d, std::string_view kind, std::string_view text) {
  double v = 0;
  if (kind == "vertices") {
    uint64_t u = 0;
    if (!parse_number(text, u))
      throw BadParameter{"vertices must be an integer from " + std::to_string(d.m()) + " (base) to " +
                         std::to_string(d.n()) + " (full); got '" + std::string(text) + "'"};
    v = double(u);
  } else if (!parse_number(text, v)) {
    throw BadParameter{std::string(kind) + " must be a number; got '" + std::string(text) + "'"};
  }
  return resolve_vertices(d, kind, v);
}

void Catalog::add(const std::string& id, const std::string& path, std::shared_ptr<const LodDataset> lod,
                  std::shared_ptr<const FileHandle> file) {
  auto d = describe(id, path, std::move(lod));
  d->file = std::move(file);
  datasets_.push_back(std::move(d));
}

void Catalog::load_dir(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".lod") files.push_back(e.path());
  if (ec) log_json({{"type", "dataset"}, {"status", "error"}, {"dir", dir.string()}, {"reason", ec.message()}});
  std::sort(files.begin(), files.end());
  for (const fs::path& p : files) {
    const std::string id = p.stem().string();
    try {
      const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
      auto opened = fd >= 0 ? std::make_shared<const FileHandle>(fd) : nullptr;
      auto lod = std::make_shared<const LodDataset>(LodDataset::open(p.string()));
      auto file = same_file(std::move(opened), p.string(), lod->file().bytes().size());
      add(id, p.string(), std::move(lod), std::move(file));
      const Dataset& d = *datasets_.back();
      log_json({{"type", "dataset"}, {"status", "loaded"}, {"id", id}, {"file", p.string()}, {"n", d.n()}, {"m", d.m()},
                {"chunks", d.lod->file().chunk_count()}, {"sendfile", d.file != nullptr}});
    } catch (const std::exception& e) {
      failed_++;
      log_json({{"type", "dataset"}, {"status", "skipped"}, {"id", id}, {"file", p.string()}, {"reason", e.what()}});
    }
  }
  if (files.empty()) log_json({{"type", "dataset"}, {"status", "none"}, {"dir", dir.string()}, {"reason", "no .lod files"}});
}

const Dataset* Catalog::find(std::string_view id) const {
  for (const auto& d : datasets_)
    if (d->id == id) return d.get();
  return nullptr;
}

std::string Catalog::list_json() const {
  json list = json::array();
  for (const auto& d : datasets_) list.push_back(d->summary);
  return json{{"datasets", list}}.dump();
}

}  // namespace lodglobe::serve
