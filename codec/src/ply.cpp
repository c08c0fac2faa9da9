// Hand-written PLY reader and writer. The reader streams the body through a fixed buffer and checks
// every count from the header against the bytes left in the file before reserving memory, so a
// hostile header cannot make it allocate more than the file could describe.
#include "lodglobe/ply.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace lodglobe {
namespace {

enum class PType : uint8_t { i8, u8, i16, u16, i32, u32, f32, f64 };
enum class Format { ascii, little, big };

bool parse_type(std::string_view s, PType& t) {
  static const std::pair<std::string_view, PType> names[] = {
      {"char", PType::i8},    {"int8", PType::i8},     {"uchar", PType::u8},  {"uint8", PType::u8},
      {"short", PType::i16},  {"int16", PType::i16},   {"ushort", PType::u16}, {"uint16", PType::u16},
      {"int", PType::i32},    {"int32", PType::i32},   {"uint", PType::u32},  {"uint32", PType::u32},
      {"float", PType::f32},  {"float32", PType::f32}, {"double", PType::f64}, {"float64", PType::f64}};
  for (const auto& [name, type] : names)
    if (s == name) return t = type, true;
  return false;
}

size_t type_size(PType t) {
  switch (t) {
    case PType::i8: case PType::u8: return 1;
    case PType::i16: case PType::u16: return 2;
    case PType::i32: case PType::u32: case PType::f32: return 4;
    case PType::f64: return 8;
  }
  return 0;
}

bool is_integer(PType t) { return t != PType::f32 && t != PType::f64; }

struct Prop {
  std::string name;
  PType type = PType::f32;
  bool list = false;
  PType count_type = PType::u8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Prop> props;
};

struct Header {
  Format format = Format::ascii;
  std::vector<Element> elements;
  double comment_radius = 0;  // from 'comment lodglobe ... radius R'; 0 = none
};

// Buffered byte source that knows its offset and, for ascii bodies, its line number.
class Input {
 public:
  explicit Input(const std::string& path) : buf_(size_t{1} << 20) {
    in_.open(path, std::ios::binary);
    if (!in_) throw InputError("cannot open '" + path + "': " + std::strerror(errno));
  }
  int get() {
    if (pos_ == end_ && !refill()) return -1;
    return static_cast<unsigned char>(buf_[pos_++]);
  }
  bool read(unsigned char* dst, size_t n) {
    while (n) {
      if (pos_ == end_ && !refill()) return false;
      const size_t k = std::min(n, end_ - pos_);
      std::memcpy(dst, buf_.data() + pos_, k);
      pos_ += k, dst += k, n -= k;
    }
    return true;
  }
  // Next whitespace-separated token (ascii body); false at end of file.
  bool token(std::string& tok) {
    tok.clear();
    int c = get();
    while (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      if (c == '\n') ++line_;
      c = get();
    }
    if (c < 0) return false;
    token_line_ = line_;
    while (c >= 0 && !std::isspace(c)) {
      if (tok.size() < 128) tok.push_back(static_cast<char>(c));  // longer is no number anyway
      c = get();
    }
    if (c == '\n') ++line_;
    return true;
  }
  uint64_t offset() const { return base_ + pos_; }
  size_t token_line() const { return token_line_; }
  void set_line(size_t l) { line_ = l; }

 private:
  bool refill() {
    base_ += end_;
    pos_ = end_ = 0;
    in_.read(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    end_ = static_cast<size_t>(in_.gcount());
    return end_ > 0;
  }
  std::ifstream in_;
  std::vector<char> buf_;
  size_t pos_ = 0, end_ = 0;
  uint64_t base_ = 0;
  size_t line_ = 1, token_line_ = 1;
};

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream ss(line);
  for (std::string w; ss >> w;) out.push_back(w);
  return out;
}

bool parse_u64(const std::string& s, uint64_t& v) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

Header read_header(Input& in, const std::string& path, size_t& lines) {
  auto fail = [&](size_t line, const std::string& what) -> InputError {
    return InputError("'" + path + "' line " + std::to_string(line) + ": " + what);
  };
  Header h;
  bool have_format = false;
  constexpr size_t kMaxLine = 4096, kMaxLines = 100000;
  for (lines = 1;; ++lines) {
    std::string line;
    int c;
    while ((c = in.get()) >= 0 && c != '\n') {
      if (line.size() >= kMaxLine) throw fail(lines, "header line longer than 4096 bytes; is this a PLY file?");
      line.push_back(static_cast<char>(c));
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (lines == 1) {
      if (line != "ply") throw InputError("'" + path + "' is not a PLY file: the first line must be 'ply'");
      continue;
    }
    if (c < 0) throw fail(lines, "end of file inside the header; 'end_header' is missing (truncated file?)");
    if (lines > kMaxLines) throw fail(lines, "header has more than 100000 lines");
    const std::vector<std::string> w = split_ws(line);
    if (w.empty()) continue;
    if (w[0] == "comment") {
      if (w.size() >= 2 && w[1] == "lodglobe")
        for (size_t k = 2; k + 1 < w.size(); ++k)
          if (w[k] == "radius") {
            double r = 0;
            const auto [p, ec] = std::from_chars(w[k + 1].data(), w[k + 1].data() + w[k + 1].size(), r);
            if (ec == std::errc() && std::isfinite(r) && r > 0) h.comment_radius = r;
            (void)p;
          }
      continue;
    }
    if (w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() != 3) throw fail(lines, "expected 'format ascii|binary_little_endian|binary_big_endian 1.0'");
      if (w[1] == "ascii") h.format = Format::ascii;
      else if (w[1] == "binary_little_endian") h.format = Format::little;
      else if (w[1] == "binary_big_endian") h.format = Format::big;
      else throw fail(lines, "unknown format '" + w[1] + "'; expected ascii, binary_little_endian or binary_big_endian");
      if (w[2] != "1.0") throw fail(lines, "unsupported PLY version '" + w[2] + "'; only 1.0 exists");
      have_format = true;
      continue;
    }
    if (w[0] == "element") {
      Element e;
      if (w.size() != 3 || !parse_u64(w[2], e.count))
        throw fail(lines, "expected 'element NAME COUNT' with a non-negative integer count");
      e.name = w[1];
      h.elements.push_back(std::move(e));
      continue;
    }
    if (w[0] == "property") {
      if (h.elements.empty()) throw fail(lines, "'property' before any 'element'");
      Prop p;
      if (w.size() == 5 && w[1] == "list") {
        p.list = true;
        if (!parse_type(w[2], p.count_type) || !is_integer(p.count_type))
          throw fail(lines, "list count type '" + w[2] + "' must be an integer type (uchar, ushort, uint, ...)");
        if (!parse_type(w[3], p.type)) throw fail(lines, "unknown property type '" + w[3] + "'");
        p.name = w[4];
      } else if (w.size() == 3 && w[1] != "list") {
        if (!parse_type(w[1], p.type)) throw fail(lines, "unknown property type '" + w[1] + "'");
        p.name = w[2];
      } else {
        throw fail(lines, "expected 'property TYPE NAME' or 'property list COUNT_TYPE ITEM_TYPE NAME'");
      }
      h.elements.back().props.push_back(std::move(p));
      continue;
    }
    throw fail(lines, "unknown header keyword '" + w[0] + "' (is 'end_header' missing?)");
  }
  if (!have_format) throw InputError("'" + path + "': the header has no 'format' line");
  return h;
}

// Reads scalars of any PLY type from the body, naming the element and record in every error.
class Body {
 public:
  Body(Input& in, Format f, const std::string& path) : in_(in), format_(f), path_(path) {
    const bool host_big = std::endian::native == std::endian::big;
    swap_ = f != Format::ascii && (f == Format::big) != host_big;
  }
  void at(const std::string& element, uint64_t index) { element_ = &element, index_ = index; }

  InputError error(const std::string& what) const {
    const std::string pos = format_ == Format::ascii ? "line " + std::to_string(in_.token_line())
                                                     : "byte " + std::to_string(in_.offset());
    return InputError("'" + path_ + "' " + *element_ + " " + std::to_string(index_) + " (" + pos + "): " + what);
  }

  double scalar(PType t) {
    if (format_ == Format::ascii) {
      if (!in_.token(tok_)) throw error("unexpected end of file; the file is truncated or the header counts are wrong");
      double v = 0;
      const auto [p, ec] = std::from_chars(tok_.data(), tok_.data() + tok_.size(), v);
      if (ec != std::errc() || p != tok_.data() + tok_.size()) throw error("'" + tok_ + "' is not a number");
      if (is_integer(t) && !(v == std::floor(v) && std::abs(v) < 9.3e18)) throw error("'" + tok_ + "' is not an integer");
      return v;
    }
    unsigned char b[8];
    const size_t n = type_size(t);
    if (!in_.read(b, n)) throw error("unexpected end of file; the file is truncated or the header counts are wrong");
    if (swap_) std::reverse(b, b + n);
    switch (t) {
      case PType::i8: return static_cast<double>(static_cast<int8_t>(b[0]));
      case PType::u8: return b[0];
      case PType::i16: return load<int16_t>(b);
      case PType::u16: return load<uint16_t>(b);
      case PType::i32: return load<int32_t>(b);
      case PType::u32: return load<uint32_t>(b);
      case PType::f32: return load<float>(b);
      case PType::f64: return load<double>(b);
    }
    return 0;
  }

  // A list length: integral and non-negative.
  uint64_t count(PType t) {
    const double v = scalar(t);
    if (v < 0) throw error("negative list length " + std::to_string(static_cast<long long>(v)));
    return static_cast<uint64_t>(v);
  }

  void skip(const Prop& p) {
    if (!p.list) return (void)scalar(p.type);
    for (uint64_t k = 0, n = count(p.count_type); k < n; ++k) scalar(p.type);  // bounded by the file size
  }

 private:
  template <class T>
  static double load(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  }
  Input& in_;
  Format format_;
  const std::string& path_;
  bool swap_ = false;
  std::string tok_;
  const std::string* element_ = nullptr;
  uint64_t index_ = 0;
};

std::string prop_names(const Element& e, bool lists) {
  std::string s;
  for (const Prop& p : e.props)
    if (p.list == lists) s += (s.empty() ? "" : ", ") + p.name;
  return s.empty() ? "none" : s;
}

int find_scalar(const Element& e, const std::string& name, const std::string& path, const char* role) {
  for (size_t i = 0; i < e.props.size(); ++i)
    if (e.props[i].name == name) {
      if (e.props[i].list)
        throw InputError("'" + path + "': vertex property '" + name + "' (" + role + ") is a list, a scalar is needed");
      return static_cast<int>(i);
    }
  throw InputError("'" + path + "': no vertex property '" + name + "' (" + role + "); available: " + prop_names(e, false) +
                   (std::string(role) == "the scalar" ? "; choose one with the property option" : ""));
}

double det3(const Vec3& a, const Vec3& b, const Vec3& c) {
  return a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0]);
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Settles the domain and normalises positions to the ScalarMesh contract.
void set_domain(ScalarMesh& m, const PlyReadOptions& o, double comment_radius, const std::string& path) {
  double zmin = INFINITY, zmax = -INFINITY, rsum = 0, rmin = INFINITY, rmax = -INFINITY;
  for (const Vec3& p : m.positions) {
    zmin = std::min(zmin, p[2]), zmax = std::max(zmax, p[2]);
    const double r = std::hypot(p[0], p[1], p[2]);
    rsum += r, rmin = std::min(rmin, r), rmax = std::max(rmax, r);
  }
  const double rmean = rsum / static_cast<double>(m.positions.size());
  Domain d;
  if (o.domain) {
    d = *o.domain;
  } else if (zmin == zmax) {
    d = Domain::plane;
  } else if (rmean > 0 && std::max(rmax - rmean, rmean - rmin) <= 1e-3 * rmean) {
    d = Domain::sphere;
  } else {
    throw InputError("'" + path + "': the vertices are neither on a sphere (|p| ranges " + num(rmin) + ".." + num(rmax) +
                     " around a mean of " + num(rmean) + ", more than 0.1%) nor in a plane (z ranges " + num(zmin) + ".." +
                     num(zmax) + "); pass the domain explicitly (--domain sphere or --domain plane)");
  }
  m.domain = d;
  if (d == Domain::plane) {
    m.radius = 1.0;
    for (Vec3& p : m.positions) p[2] = 0.0;  // forced plane: orthographic projection onto z = 0
    return;
  }
  for (size_t i = 0; i < m.positions.size(); ++i) {
    Vec3& p = m.positions[i];
    const double r = std::hypot(p[0], p[1], p[2]);
    if (!(r > 0)) throw InputError("'" + path + "': vertex " + std::to_string(i) + " is at the origin; it cannot be put on a sphere");
    p = {p[0] / r, p[1] / r, p[2] / r};
  }
  // The exact radius recorded by write_ply, unless the coordinates say otherwise.
  m.radius = comment_radius > 0 && std::abs(comment_radius - rmean) <= 1e-3 * comment_radius ? comment_radius : rmean;
}

// Makes every face counter-clockwise (outside / +z): flips an all-clockwise mesh, refuses a mixed one.
void orient(ScalarMesh& m, const std::string& path) {
  size_t ccw = 0, cw = 0, first_ccw = 0, first_cw = 0;
  for (size_t f = 0; f < m.triangles.size(); ++f) {
    const Vec3& a = m.positions[m.triangles[f][0]];
    const Vec3& b = m.positions[m.triangles[f][1]];
    const Vec3& c = m.positions[m.triangles[f][2]];
    const double s = m.domain == Domain::sphere ? det3(a, b, c)
                                                : (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    if (s > 0) first_ccw = ccw++ ? first_ccw : f;
    else if (s < 0) first_cw = cw++ ? first_cw : f;
    else throw InputError("'" + path + "': face " + std::to_string(f) + " has zero area (collinear vertices); remove degenerate faces first");
  }
  if (ccw && cw)
    throw InputError("'" + path + "': faces are not consistently oriented (face " + std::to_string(first_ccw) +
                     " is counter-clockwise, face " + std::to_string(first_cw) + " clockwise; " + std::to_string(cw) + " of " +
                     std::to_string(m.triangles.size()) + " are clockwise); re-orient the faces coherently first");
  if (cw)
    for (Triangle& t : m.triangles) std::swap(t[1], t[2]);
}

}  // namespace

ScalarMesh read_ply(const std::string& path, const PlyReadOptions& o) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError("no such file '" + path + "'; give the path of a .ply mesh");
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("'" + path + "' is not a regular file; give the path of a .ply mesh");
  const uint64_t fsize = std::filesystem::file_size(path, ec);
  Input in(path);
  size_t header_lines = 0;
  const Header h = read_header(in, path, header_lines);
  const uint64_t body = fsize - std::min<uint64_t>(fsize, in.offset());

  // No element may claim more records than the remaining bytes could hold.
  uint64_t budget = body + 1;
  for (const Element& e : h.elements) {
    uint64_t min_bytes = 0;
    for (const Prop& p : e.props)
      min_bytes += h.format == Format::ascii ? 2 : type_size(p.list ? p.count_type : p.type);
    if (min_bytes == 0) continue;
    if (e.count > budget / min_bytes)
      throw InputError("'" + path + "': the header declares " + std::to_string(e.count) + " " + e.name + " records but only " +
                       std::to_string(body) + " bytes follow it; the file is truncated or the header is wrong");
    budget -= e.count * min_bytes;
  }

  const Element* vertex = nullptr;
  const Element* face = nullptr;
  for (const Element& e : h.elements) {
    if (e.name == "vertex" && !vertex) vertex = &e;
    if (e.name == "face" && !face) face = &e;
  }
  if (!vertex) throw InputError("'" + path + "': no 'vertex' element in the header");
  if (!face) throw InputError("'" + path + "': no 'face' element in the header; lodglobe needs a triangle mesh, not a point cloud");
  if (vertex->count == 0) throw InputError("'" + path + "': the vertex element is empty");
  if (vertex->count >= std::numeric_limits<uint32_t>::max())
    throw InputError("'" + path + "': " + std::to_string(vertex->count) + " vertices exceed the 32-bit index limit");
  if (face->count == 0) throw InputError("'" + path + "': the face element is empty");
  const int ix = find_scalar(*vertex, "x", path, "the x coordinate");
  const int iy = find_scalar(*vertex, "y", path, "the y coordinate");
  const int iz = find_scalar(*vertex, "z", path, "the z coordinate");
  const int iv = find_scalar(*vertex, o.property, path, "the scalar");
  const int ik = o.keep_property.empty() ? -1 : find_scalar(*vertex, o.keep_property, path, "the keep mask");
  int ilist = -1;
  for (const char* name : {"vertex_indices", "vertex_index"})
    for (size_t i = 0; i < face->props.size() && ilist < 0; ++i)
      if (face->props[i].name == name && face->props[i].list) ilist = static_cast<int>(i);
  if (ilist < 0)
    throw InputError("'" + path + "': the face element has no list property 'vertex_indices' or 'vertex_index'; its lists: " +
                     prop_names(*face, true));
  if (!is_integer(face->props[static_cast<size_t>(ilist)].type))
    throw InputError("'" + path + "': face property '" + face->props[static_cast<size_t>(ilist)].name + "' must hold integers");

  ScalarMesh m;
  const size_t nv = static_cast<size_t>(vertex->count);
  m.positions.reserve(nv);
  m.values.reserve(nv);
  if (ik >= 0) m.keep.reserve(nv);
  m.triangles.reserve(static_cast<size_t>(face->count));
  Body b(in, h.format, path);
  in.set_line(header_lines + 1);
  std::vector<double> rec;
  for (const Element& e : h.elements) {
    const bool is_vertex = &e == vertex, is_face = &e == face;
    rec.assign(e.props.size(), 0.0);
    for (uint64_t r = 0; r < e.count; ++r) {
      b.at(e.name, r);
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Prop& p = e.props[k];
        if (is_face && static_cast<int>(k) == ilist) {
          const uint64_t n = b.count(p.count_type);
          if (n != 3)
            throw b.error("face has " + std::to_string(n) + " vertices; only triangles are supported, triangulate the mesh first");
          Triangle t;
          for (uint32_t& v : t) {
            const double x = b.scalar(p.type);
            if (x < 0 || x >= static_cast<double>(nv))
              throw b.error("vertex index " + std::to_string(static_cast<long long>(x)) + " is out of range 0.." + std::to_string(nv - 1));
            v = static_cast<uint32_t>(x);
          }
          if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) throw b.error("face repeats a vertex; remove degenerate faces first");
          m.triangles.push_back(t);
        } else if (is_vertex && !p.list) {
          rec[k] = b.scalar(p.type);
        } else {
          b.skip(p);
        }
      }
      if (is_vertex) {
        const Vec3 pos = {rec[static_cast<size_t>(ix)], rec[static_cast<size_t>(iy)], rec[static_cast<size_t>(iz)]};
        if (!std::isfinite(pos[0]) || !std::isfinite(pos[1]) || !std::isfinite(pos[2])) throw b.error("position is not finite");
        const double v = rec[static_cast<size_t>(iv)];
        if (!std::isfinite(v)) throw b.error("property '" + o.property + "' is " + num(v) + "; values must be finite");
        m.positions.push_back(pos);
        m.values.push_back(v);
        if (ik >= 0) m.keep.push_back(rec[static_cast<size_t>(ik)] != 0 ? 1 : 0);
      }
    }
  }
  set_domain(m, o, h.comment_radius, path);
  orient(m, path);
  return m;
}

namespace {

// Little-endian append, independent of the host byte order.
template <class T>
void put(std::string& out, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof v);
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(reinterpret_cast<const char*>(b), sizeof b);
}

template <class T>
void put_text(std::string& out, T v) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest form that reads back exactly
  out.append(buf, r.ptr);
}

bool valid_name(const std::string& s) {
  return !s.empty() && std::none_of(s.begin(), s.end(), [](char c) { return std::isspace(static_cast<unsigned char>(c)); });
}

// Refuses what write_ply cannot write, before anything is created or written.
void check_ply_writable(const ScalarMesh& m, const PlyWriteOptions& o) {
  const size_t nv = m.positions.size();
  if (m.values.size() != nv) throw std::invalid_argument("write_ply: values and positions differ in size");
  if (!m.keep.empty() && m.keep.size() != nv) throw std::invalid_argument("write_ply: keep and positions differ in size");
  for (const Triangle& t : m.triangles)
    if (t[0] >= nv || t[1] >= nv || t[2] >= nv) throw std::invalid_argument("write_ply: triangle index out of range");
  if (m.domain == Domain::sphere && !(m.radius > 0 && std::isfinite(m.radius)))
    throw std::invalid_argument("write_ply: a sphere mesh needs a positive radius");
  if (!valid_name(o.property)) throw InputError("PLY property name '" + o.property + "' must be non-empty without spaces");
  if (!m.keep.empty() && (!valid_name(o.keep_property) || o.keep_property == o.property))
    throw InputError("PLY keep property name '" + o.keep_property + "' must be non-empty, without spaces and differ from the scalar's");
  if (!o.no_data.empty() && o.no_data.size() != nv) throw std::invalid_argument("write_ply: no_data and positions differ in size");
  if (!o.no_data.empty() && (!valid_name(o.no_data_property) || o.no_data_property == o.property ||
                             (!m.keep.empty() && o.no_data_property == o.keep_property)))
    throw InputError("PLY no-data property name '" + o.no_data_property + "' must be non-empty, without spaces and differ from the others");
  if (!o.double_precision)
    for (size_t i = 0; i < nv; ++i)
      if (std::abs(m.values[i]) > std::numeric_limits<float>::max())
        throw InputError("value " + num(m.values[i]) + " at vertex " + std::to_string(i) + " does not fit a float; write with double precision");
}

// Produces the PLY bytes in pieces of about 1 MiB handed to `sink`, so that a file is written
// without ever holding all of it in memory.
template <class Sink>
void emit_ply(const ScalarMesh& m, const PlyWriteOptions& o, Sink&& sink) {
  const size_t nv = m.positions.size();
  const char* ftype = o.double_precision ? "double" : "float";
  std::string s = "ply\nformat ";
  s += o.binary ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
  s += "comment lodglobe domain " + std::string(to_string(m.domain));
  if (m.domain == Domain::sphere) {
    char r[40];
    const auto res = std::to_chars(r, r + sizeof r, m.radius);
    s += " radius " + std::string(r, res.ptr);
  }
  s += "\nelement vertex " + std::to_string(nv) + "\n";
  for (const char* c : {"x", "y", "z"}) s += std::string("property ") + ftype + " " + c + "\n";
  s += std::string("property ") + ftype + " " + o.property + "\n";
  if (!m.keep.empty()) s += "property uchar " + o.keep_property + "\n";
  if (!o.no_data.empty()) s += "property uchar " + o.no_data_property + "\n";
  s += "element face " + std::to_string(m.triangles.size()) + "\nproperty list uchar uint vertex_indices\nend_header\n";

  auto flush = [&](bool force) {
    if (force || s.size() >= (size_t{1} << 20)) {
      sink(s);
      s.clear();
    }
  };
  const double scale = m.domain == Domain::sphere ? m.radius : 1.0;  // physical coordinates for viewers
  for (size_t i = 0; i < nv; ++i) {
    const double xyzv[4] = {m.positions[i][0] * scale, m.positions[i][1] * scale, m.positions[i][2] * scale, m.values[i]};
    for (int k = 0; k < 4; ++k) {
      if (o.binary) o.double_precision ? put(s, xyzv[k]) : put(s, static_cast<float>(xyzv[k]));
      else {
        if (k) s += ' ';
        o.double_precision ? put_text(s, xyzv[k]) : put_text(s, static_cast<float>(xyzv[k]));
      }
    }
    if (!m.keep.empty()) {
      const uint8_t k = m.keep[i] ? 1 : 0;
      if (o.binary) put(s, k);
      else s += k ? " 1" : " 0";
    }
    if (!o.no_data.empty()) {
      const uint8_t k = o.no_data[i] ? 1 : 0;
      if (o.binary) put(s, k);
      else s += k ? " 1" : " 0";
    }
    if (!o.binary) s += '\n';
    flush(false);
  }
  for (const Triangle& t : m.triangles) {
    if (o.binary) {
      put(s, uint8_t{3});
      for (uint32_t v : t) put(s, v);
    } else {
      s += '3';
      for (uint32_t v : t) s += ' ', put_text(s, v);
      s += '\n';
    }
    flush(false);
  }
  flush(true);
}

}  // namespace

void write_ply(const std::string& path, const ScalarMesh& m, const PlyWriteOptions& o) {
  check_ply_writable(m, o);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError("cannot write '" + path + "': " + std::strerror(errno) + "; check that the directory exists and is writable");
  emit_ply(m, o, [&](const std::string& piece) { out.write(piece.data(), static_cast<std::streamsize>(piece.size())); });
  out.close();
  if (!out) throw InputError("writing '" + path + "' failed (disk full or I/O error)");
}

std::vector<uint8_t> write_ply_bytes(const ScalarMesh& m, const PlyWriteOptions& o) {
  check_ply_writable(m, o);
  std::vector<uint8_t> bytes;
  emit_ply(m, o, [&](const std::string& piece) { bytes.insert(bytes.end(), piece.begin(), piece.end()); });
  return bytes;
}

void write_ply(const std::string& path, const ScalarMesh& mesh, bool binary, const std::string& property) {
  PlyWriteOptions o;
  o.binary = binary;
  o.property = property;
  write_ply(path, mesh, o);
}

}  // namespace lodglobe
