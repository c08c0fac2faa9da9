#include "lodglobe/hierarchy_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace lodglobe {

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

namespace {

constexpr char kMagic[8] = {'L', 'O', 'D', 'G', 'L', 'O', 'B', 'E'};

class Writer {
 public:
  template <class T>
  void pod(const T& v) { raw(&v, sizeof(T)); }
  void raw(const void* p, size_t n) {
    const auto* b = static_cast<const char*>(p);
    buf_.insert(buf_.end(), b, b + n);
  }
  template <class T>
  void array(const std::vector<T>& v) {
    pod(uint64_t(v.size()));
    raw(v.data(), v.size() * sizeof(T));
  }
  std::vector<char>& bytes() { return buf_; }

 private:
  std::vector<char> buf_;
};

class Reader {
 public:
  Reader(const std::string& path, const std::vector<char>& b) : path_(path), b_(b) {}
  template <class T>
  T pod(const char* what) {
    T v;
    need(sizeof(T), what);
    std::memcpy(&v, b_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  template <class T>
  void array(std::vector<T>& v, const char* what) {
    const uint64_t n = pod<uint64_t>(what);
    if (n > (b_.size() - pos_) / sizeof(T)) fail(std::string(what) + ": count " + std::to_string(n) + " exceeds the file size");
    v.resize(size_t(n));
    std::memcpy(v.data(), b_.data() + pos_, size_t(n) * sizeof(T));
    pos_ += size_t(n) * sizeof(T);
  }
  std::string string(size_t n, const char* what) {
    need(n, what);
    std::string s(b_.data() + pos_, n);
    pos_ += n;
    return s;
  }
  size_t pos() const { return pos_; }
  [[noreturn]] void fail(const std::string& msg) const {
    throw InputError(path_ + ": " + msg + " (at byte " + std::to_string(pos_) + "); the file is corrupt or not a lodglobe hierarchy — rebuild it with `lodglobe build`");
  }

 private:
  void need(size_t n, const char* what) {
    if (n > b_.size() - pos_) fail(std::string("truncated while reading ") + what);
  }
  const std::string& path_;
  const std::vector<char>& b_;
  size_t pos_ = 0;
};

// The arrays of the file, in file order, with their names; shared by the writer and the reader so
// the two cannot disagree. H is Hierarchy or const Hierarchy.
template <class H, class F>
void for_each_array(H& h, F&& f) {
  f(h.positions, "positions");
  f(h.original_values, "original values");
  f(h.locked, "locked flags");
  f(h.base_vertices, "base vertices");
  f(h.base_values, "base values");
  f(h.base_triangles, "base triangles");
  f(h.removed, "removed vertices");
  f(h.detail, "detail coefficients");
  f(h.ring_offset, "ring offsets");
  f(h.ring, "rings");
  f(h.coarse_offset, "coarse offsets");
  f(h.coarse, "coarse triangles");
}

}  // namespace

void write_hierarchy_file(const std::string& path, const Hierarchy& h, const nlohmann::json& metadata) {
  Writer w;
  w.raw(kMagic, 8);
  w.pod(kHierarchyFileVersion);
  w.pod(uint32_t(0));
  nlohmann::json meta = metadata;
  meta["domain"] = to_string(h.domain);
  meta["radius"] = h.radius;
  meta["k"] = h.k;
  meta["cost"] = to_string(h.cost);
  meta["lock_mode"] = to_string(h.lock_mode);
  meta["keep_isovalues"] = h.keep_isovalues;
  meta["n"] = h.n();
  meta["m"] = h.m();
  const std::string js = meta.dump();
  w.pod(uint64_t(js.size()));
  w.raw(js.data(), js.size());
  for_each_array(h, [&](const auto& v, const char*) { w.array(v); });
  const uint32_t crc = crc32(w.bytes().data(), w.bytes().size());
  w.pod(crc);

  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw InputError("cannot create " + tmp + ": " + std::strerror(errno) + " (is the output directory writable?)");
  const char* p = w.bytes().data();
  size_t left = w.bytes().size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError("cannot write " + tmp + ": " + err);
    }
    p += n;
    left -= size_t(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw InputError("cannot flush " + tmp + ": " + std::strerror(errno));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    throw InputError("cannot rename " + tmp + " to " + path + ": " + std::strerror(errno));
  }
}

HierarchyFile read_hierarchy_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + path + ": " + std::strerror(errno));
  const std::vector<char> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_hierarchy_file(path, b);
}

HierarchyFile parse_hierarchy_file(const std::string& path, const std::vector<char>& b) {
  Reader r(path, b);
  if (r.string(8, "magic") != std::string(kMagic, 8)) r.fail("not a lodglobe hierarchy (bad magic)");
  const uint32_t version = r.pod<uint32_t>("version");
  if (version != kHierarchyFileVersion)
    r.fail("format version " + std::to_string(version) + " is not supported (this lodglobe reads version " + std::to_string(kHierarchyFileVersion) + ")");
  r.pod<uint32_t>("flags");
  if (b.size() < 4) r.fail("too short");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, b.data() + b.size() - 4, 4);
  if (crc32(b.data(), b.size() - 4) != stored_crc) r.fail("checksum mismatch");
  HierarchyFile f;
  const uint64_t jn = r.pod<uint64_t>("metadata length");
  if (jn > b.size()) r.fail("metadata length exceeds the file size");
  try {
    f.metadata = nlohmann::json::parse(r.string(size_t(jn), "metadata"));
  } catch (const nlohmann::json::exception& e) {
    r.fail(std::string("metadata is not valid JSON: ") + e.what());
  }
  Hierarchy& h = f.hierarchy;
  try {
    h.domain = f.metadata.at("domain").get<std::string>() == "sphere" ? Domain::sphere : Domain::plane;
    h.radius = f.metadata.at("radius").get<double>();
    h.k = f.metadata.at("k").get<int>();
    h.cost = parse_cost(f.metadata.at("cost").get<std::string>());
    h.lock_mode = parse_lock_mode(f.metadata.at("lock_mode").get<std::string>());
    h.keep_isovalues = f.metadata.at("keep_isovalues").get<std::vector<double>>();
  } catch (const nlohmann::json::exception& e) {
    r.fail(std::string("metadata lacks a field: ") + e.what());
  }
  if (h.k < 1 || h.k > 8) r.fail("K = " + std::to_string(h.k) + " out of range");
  for_each_array(h, [&](auto& v, const char* what) { r.array(v, what); });
  if (r.pos() + 4 != b.size()) r.fail("trailing bytes after the arrays");

  // Invariants the refiner relies on.
  const size_t n = h.positions.size(), removals = h.removed.size();
  if (h.original_values.size() != n || h.locked.size() != n) r.fail("per-vertex arrays disagree in length");
  if (h.base_values.size() != h.base_vertices.size()) r.fail("base values and base vertices disagree in length");
  if (h.base_vertices.size() + removals != n) r.fail("base vertices + removals != n");
  if (h.detail.size() != removals || h.ring_offset.size() != removals + 1 || h.coarse_offset.size() != removals + 1)
    r.fail("removal arrays disagree in length");
  if (h.ring_offset[0] != 0 || h.coarse_offset[0] != 0) r.fail("offsets do not start at 0");
  for (size_t i = 0; i < removals; ++i) {
    const uint32_t l = h.ring_offset[i + 1] - h.ring_offset[i];
    if (h.ring_offset[i + 1] < h.ring_offset[i] || h.ring_offset[i + 1] > h.ring.size() || l < 3 || l > kMaxRingSize)
      r.fail("ring of removal " + std::to_string(i) + " is malformed");
    if (h.coarse_offset[i + 1] < h.coarse_offset[i] || h.coarse_offset[i + 1] > h.coarse.size() ||
        h.coarse_offset[i + 1] - h.coarse_offset[i] != l - 2)
      r.fail("coarse triangles of removal " + std::to_string(i) + " are malformed");
    if (h.removed[i] >= n) r.fail("removal " + std::to_string(i) + " names vertex " + std::to_string(h.removed[i]) + " >= n");
  }
  for (uint32_t v : h.ring)
    if (v >= n) r.fail("a ring names vertex " + std::to_string(v) + " >= n");
  for (uint32_t v : h.base_vertices)
    if (v >= n) r.fail("a base vertex id " + std::to_string(v) + " >= n");
  for (const auto& t : h.base_triangles)
    for (uint32_t v : t)
      if (v >= n) r.fail("a base triangle names vertex " + std::to_string(v) + " >= n");
  return f;
}

}  // namespace lodglobe
