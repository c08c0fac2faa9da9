// Draco encoding and decoding. The only translation unit that includes Draco's headers.
#include "lodglobe/draco_io.hpp"

#include <draco/attributes/attribute_quantization_transform.h>
#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/core/quantization_utils.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

#include "draco_payload.hpp"

namespace lodglobe {
namespace {

constexpr const char* kDomainKey = "lodglobe_domain";
constexpr const char* kRadiusKey = "lodglobe_radius";
constexpr int kMaxBits = 30;  // Draco's own limit for quantization bits
// Draco's entropy coder builds a histogram of 4 bytes per possible symbol: 2^30 symbols take 4 GiB
// and 25 s (measured with 1.5.5). Above 2^22 (16 MiB) integers are stored raw instead.
constexpr int kMaxEntropyBits = 22;

std::string num(double v) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Draco's explicit quantization grid, with Draco's own Quantizer and Dequantizer and the float
// subtraction and addition around them that AttributeQuantizationTransform does (quantize
// x - origin, dequantize then add origin), so that the results are Draco's to the last bit.
class Grid {
 public:
  Grid(int bits, const float* origin, float range) : max_q_((int32_t{1} << bits) - 1), range_(range) {
    std::copy(origin, origin + 3, origin_);
    quantizer_.Init(range, max_q_);
    dequantizer_.Init(range, max_q_);
  }
  // False when x is outside [origin, origin + range] by more than half a step. q may be max_q + 1:
  // at high bits float rounds (2^bits - 1) / range up, so the far edge lands one step beyond, and
  // Draco (which does not clamp) encodes and decodes that value like any other.
  bool quantize(float x, int c, int32_t& q) const {
    // Checked in double first: a far-away x would overflow Draco's float-to-int conversion.
    const double d = double(x) - double(origin_[c]);
    if (!(d > -double(range_) && d < 2 * double(range_))) return false;
    q = quantizer_.QuantizeFloat(x - origin_[c]);
    return q >= 0 && q <= max_q_ + 1;
  }
  int32_t max_q() const { return max_q_; }
  float dequantize(int32_t q, int c) const { return dequantizer_.DequantizeFloat(q) + origin_[c]; }

 private:
  int32_t max_q_;
  float range_;
  float origin_[3];
  draco::Quantizer quantizer_;
  draco::Dequantizer dequantizer_;
};

void check_bits(int bits, const char* what, bool zero_allowed) {
  if (bits < (zero_allowed ? 0 : 1) || bits > kMaxBits)
    throw InputError(std::string(what) + " " + std::to_string(bits) + " is out of range; use " +
                     (zero_allowed ? "0 (no quantization) or " : "") + "1.." + std::to_string(kMaxBits));
}

void check_grid(int bits, const std::array<float, 3>& origin, float range) {
  check_bits(bits, "position quantization bits", false);
  if (!(range > 0) || !std::isfinite(range))
    throw InputError("Draco grid range " + num(range) + " must be positive and finite");
  for (float o : origin)
    if (!std::isfinite(o)) throw InputError("Draco grid origin " + num(o) + " must be finite");
}

// A decoded point or input vertex as the bit patterns Draco stores before its inverse transforms:
// quantized integers for quantized attributes, the raw 32 bits otherwise. Equal keys = equal data.
using Key = std::array<uint32_t, 4>;
struct KeyHash {
  size_t operator()(const Key& k) const {
    uint64_t h = 0x9E3779B97F4A7C15ull;
    for (uint32_t v : k) h = (h ^ v) * 0xBF58476D1CE4E5B9ull, h ^= h >> 29;
    return static_cast<size_t>(h);
  }
};

// Quantization parameters that the decoder reports for an attribute whose transform was skipped.
struct Transform {
  bool quantized = false;
  std::vector<float> min;
  float range = 1;
  int bits = 0;
};

Transform transform_of(const draco::PointAttribute& a) {
  Transform t;
  draco::AttributeQuantizationTransform q;
  if (!q.InitFromAttribute(a)) return t;
  t.quantized = true;
  t.min = q.min_values();
  t.range = q.range();
  t.bits = q.quantization_bits();
  return t;
}

int add_attribute(draco::Mesh& dm, draco::GeometryAttribute::Type type, int components, draco::DataType dt,
                  bool normalized, const void* data, size_t value_bytes) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<uint8_t>(components), dt, normalized, static_cast<int64_t>(value_bytes), 0);
  const int id = dm.AddAttribute(ga, /*identity_mapping=*/true, dm.num_points());
  dm.attribute(id)->buffer()->Write(0, data, value_bytes * dm.num_points());
  return id;
}

void validate_payload(const detail::DracoPayload& p, const DracoEncodeOptions& o) {
  const size_t n = p.positions.size();
  if (n == 0 || p.triangles.empty()) throw InputError("Draco: cannot encode a mesh without triangles");
  if (n > size_t{std::numeric_limits<int32_t>::max()}) throw InputError("Draco: too many vertices (" + std::to_string(n) + ")");
  if (p.int_values.empty() ? p.values.size() != n : p.int_values.size() != n)
    throw std::invalid_argument("encode_draco: values and positions differ in size");
  if (!p.texcoords.empty() && p.texcoords.size() != n) throw std::invalid_argument("encode_draco: texcoords and positions differ in size");
  if (!p.no_data.empty() && p.no_data.size() != n) throw std::invalid_argument("encode_draco: no_data and positions differ in size");
  for (size_t i = 0; i < p.texcoords.size(); ++i)
    if (!std::isfinite(p.texcoords[i][0]) || !std::isfinite(p.texcoords[i][1]))
      throw std::invalid_argument("encode_draco: texcoord " + std::to_string(i) + " is not finite");
  for (size_t i = 0; i < n; ++i)
    for (float x : p.positions[i])
      if (!std::isfinite(x)) throw std::invalid_argument("encode_draco: position " + std::to_string(i) + " is not finite (or does not fit a float)");
  if (!p.int_values.empty()) {
    // Draco 1.5's integer coder fails (or crashes) when max - min reaches 2^31 - 1.
    const auto [lo, hi] = std::minmax_element(p.int_values.begin(), p.int_values.end());
    if (int64_t{*hi} - int64_t{*lo} > int64_t{std::numeric_limits<int32_t>::max()} - 1)
      throw InputError("integer values span " + std::to_string(*lo) + ".." + std::to_string(*hi) +
                       "; Draco encodes integer attributes spanning at most 2^31 - 2");
  }
  for (size_t i = 0; i < p.values.size(); ++i)
    if (!std::isfinite(p.values[i])) throw std::invalid_argument("encode_draco: value " + std::to_string(i) + " is not finite (or does not fit a float)");
  for (size_t t = 0; t < p.triangles.size(); ++t) {
    const Triangle& tr = p.triangles[t];
    if (tr[0] >= n || tr[1] >= n || tr[2] >= n) throw std::invalid_argument("encode_draco: triangle " + std::to_string(t) + " has an index out of range");
    if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) throw std::invalid_argument("encode_draco: triangle " + std::to_string(t) + " repeats a vertex");
  }
  if (p.domain == Domain::sphere && !(p.radius > 0 && std::isfinite(p.radius)))
    throw std::invalid_argument("encode_draco: a sphere mesh needs a positive radius");

  check_bits(o.position_bits, "position quantization bits", true);
  check_bits(o.value_bits, "value quantization bits", true);
  if (o.speed < 0 || o.speed > 10) throw InputError("Draco speed " + std::to_string(o.speed) + " is out of range; use 0 (smallest) .. 10 (fastest)");
  if (!std::isfinite(o.position_range) || o.position_range < 0)
    throw InputError("Draco grid range " + num(o.position_range) + " must be 0 (bounding box) or positive");
  if (o.position_range > 0) {
    if (o.position_bits == 0) throw InputError("an explicit Draco grid needs position quantization bits (1.." + std::to_string(kMaxBits) + "), not 0");
    check_grid(o.position_bits, o.position_origin, o.position_range);
    const Grid g(o.position_bits, o.position_origin.data(), o.position_range);
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        int32_t q;
        if (!g.quantize(p.positions[i][c], c, q))
          throw InputError("position " + std::to_string(i) + " coordinate " + std::to_string(c) + " (" + num(p.positions[i][c]) +
                           ") lies outside the Draco grid [" + num(o.position_origin[c]) + ", " +
                           num(double(o.position_origin[c]) + o.position_range) + "]; widen the grid");
      }
  }
}

std::vector<uint32_t> match_decoded_points(const detail::DracoPayload& p, const draco::Mesh& dm, const draco::PointAttribute& pos,
                                           const Transform& tp, const draco::PointAttribute& val, const Transform& tv) {
  // Key of input vertex i, computed with the quantization parameters the decoder reports, so that
  // it equals the key of every decoded point that came from it.
  const float value_origin[3] = {tv.quantized ? tv.min[0] : 0.f, 0, 0};
  const Grid pos_grid(tp.quantized ? tp.bits : 1, tp.quantized ? tp.min.data() : value_origin, tp.range);
  const Grid val_grid(tv.quantized ? tv.bits : 1, value_origin, tv.range);
  auto input_key = [&](size_t i) {
    Key k{};
    for (int c = 0; c < 3; ++c) {
      int32_t q = 0;
      if (!tp.quantized) k[c] = std::bit_cast<uint32_t>(p.positions[i][c]);
      else if (pos_grid.quantize(p.positions[i][c], c, q)) k[c] = static_cast<uint32_t>(q);
      else throw std::logic_error("encode_draco: Draco's grid does not hold an input position");
    }
    int32_t q = 0;
    if (!p.int_values.empty()) k[3] = static_cast<uint32_t>(p.int_values[i]);
    else if (!tv.quantized) k[3] = std::bit_cast<uint32_t>(p.values[i]);
    else if (val_grid.quantize(p.values[i], 0, q)) k[3] = static_cast<uint32_t>(q);
    else throw std::logic_error("encode_draco: Draco's range does not hold an input value");
    return k;
  };
  std::vector<bool> referenced(p.positions.size(), false);
  for (const Triangle& t : p.triangles)
    for (uint32_t v : t) referenced[v] = true;
  constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();
  std::unordered_map<Key, std::pair<uint32_t, uint32_t>, KeyHash> by_key;  // first vertex, a second one or kNone
  by_key.reserve(p.positions.size());
  for (size_t i = 0; i < p.positions.size(); ++i) {
    if (!referenced[i]) continue;  // edgebreaker drops vertices no triangle uses
    auto [it, fresh] = by_key.try_emplace(input_key(i), static_cast<uint32_t>(i), kNone);
    if (!fresh && it->second.second == kNone) it->second.second = static_cast<uint32_t>(i);
  }

  std::vector<uint32_t> order(dm.num_points());
  for (uint32_t pt = 0; pt < dm.num_points(); ++pt) {
    Key k{};
    pos.GetMappedValue(draco::PointIndex(pt), k.data());  // 3 x int32 quantized, or 3 x float32
    val.GetMappedValue(draco::PointIndex(pt), &k[3]);     // int32, quantized int32 or float32
    const auto it = by_key.find(k);
    if (it == by_key.end()) throw std::logic_error("encode_draco: a decoded point matches no input vertex");
    if (it->second.second != kNone)
      throw InputError("vertices " + std::to_string(it->second.first) + " and " + std::to_string(it->second.second) +
                       " have the same quantized position and value, so the decoded vertex order is ambiguous; "
                       "use more position bits");
    order[pt] = it->second.first;
  }
  return order;
}

// How many points a Draco decoder returns for these triangles, without decoding, or -1 when that
// is not certain. Edgebreaker keeps every face and every used vertex, and its corner table splits a
// vertex whose faces form several fans (touch at the vertex only) into one point per fan: so the
// count is the number of fans over all vertices. Certain when every vertex is used and, around each
// vertex, each directed edge appears once (otherwise edges are non-manifold or inconsistently
// oriented, and Draco breaks them in ways not modelled here). O(faces): each vertex's fans are
// walked over its own short list of faces. (A glb split into parts can pinch a part at a seam.)
constexpr size_t kMaxFanWalk = 64;  // faces around one vertex; beyond (rare), decode instead
int64_t decoded_point_count(size_t n, std::span<const Triangle> triangles) {
  std::vector<uint32_t> start(n + 1, 0);
  for (const Triangle& t : triangles)
    for (uint32_t v : t) ++start[v + 1];
  for (size_t v = 0; v < n; ++v) {
    if (start[v + 1] == 0) return -1;  // unused: dropped
    start[v + 1] += start[v];
  }
  // Around each vertex v, each face (v, b, c) in CCW order as its (b, c).
  std::vector<std::array<uint32_t, 2>> around(start[n]);
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (const Triangle& t : triangles)
      for (int c = 0; c < 3; ++c) around[fill[t[c]]++] = {t[(c + 1) % 3], t[(c + 2) % 3]};
  }
  int64_t points = 0;
  std::vector<uint8_t> seen;
  for (size_t v = 0; v < n; ++v) {
    const std::span<const std::array<uint32_t, 2>> f(around.data() + start[v], start[v + 1] - start[v]);
    const size_t k = f.size();
    if (k > kMaxFanWalk) return -1;  // the walks below are quadratic in a vertex's faces
    for (size_t i = 0; i < k; ++i)
      for (size_t j = i + 1; j < k; ++j)
        if (f[i][0] == f[j][0] || f[i][1] == f[j][1]) return -1;  // a directed edge twice
    // (v, b, c) and (v, b', c') share the edge v-b when c' == b. Each fan is walked one way from
    // any of its faces and, when it is open, the other way.
    auto find = [&](int side, uint32_t w) -> size_t {
      for (size_t j = 0; j < k; ++j)
        if (f[j][side] == w) return j;
      return k;
    };
    seen.assign(k, 0);
    for (size_t first = 0; first < k; ++first) {
      if (seen[first]) continue;
      ++points;
      seen[first] = 1;
      bool closed = false;
      for (size_t cur = first;;) {
        const size_t next = find(1, f[cur][0]);
        if (next == k) break;
        if (next == first) {
          closed = true;
          break;
        }
        if (seen[next]) return -1;  // cannot happen with unique directed edges; be safe
        seen[next] = 1;
        cur = next;
      }
      if (!closed)
        for (size_t cur = first;;) {
          const size_t prev = find(0, f[cur][1]);
          if (prev == k) break;
          if (seen[prev]) return -1;
          seen[prev] = 1;
          cur = prev;
        }
    }
  }
  return points;
}

}  // namespace

namespace detail {

DracoEncoded encode_draco_payload(const DracoPayload& p, const DracoEncodeOptions& o, bool want_order, bool want_bounds) {
  validate_payload(p, o);
  const size_t n = p.positions.size();

  draco::Mesh dm;
  dm.set_num_points(static_cast<uint32_t>(n));
  const int pos_id = add_attribute(dm, draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, false, p.positions.data(), 12);
  const bool ints = !p.int_values.empty();
  const int val_id = ints ? add_attribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_INT32, false, p.int_values.data(), 4)
                          : add_attribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32, false, p.values.data(), 4);
  const int tex_id = p.texcoords.empty() ? -1 : add_attribute(dm, draco::GeometryAttribute::TEX_COORD, 2, draco::DT_FLOAT32, false, p.texcoords.data(), 8);
  const int no_data_id = p.no_data.empty() ? -1 : add_attribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8, false, p.no_data.data(), 1);
  dm.SetNumFaces(p.triangles.size());
  for (size_t t = 0; t < p.triangles.size(); ++t) {
    const Triangle& tr = p.triangles[t];
    dm.SetFace(draco::FaceIndex(static_cast<uint32_t>(t)),
               {draco::PointIndex(tr[0]), draco::PointIndex(tr[1]), draco::PointIndex(tr[2])});
  }
  if (p.lodglobe_metadata) {
    auto gm = std::make_unique<draco::GeometryMetadata>();
    gm->AddEntryString(kDomainKey, to_string(p.domain));
    gm->AddEntryDouble(kRadiusKey, p.radius);
    dm.AddMetadata(std::move(gm));
    auto am = std::make_unique<draco::AttributeMetadata>();
    if (!o.value_name.empty()) am->AddEntryString("name", o.value_name);
    if (!o.units.empty()) am->AddEntryString("units", o.units);
    if (am->num_entries() > 0) dm.AddAttributeMetadata(val_id, std::move(am));
    if (no_data_id >= 0) {
      auto nm = std::make_unique<draco::AttributeMetadata>();
      nm->AddEntryString("name", "no_data");
      dm.AddAttributeMetadata(no_data_id, std::move(nm));
    }
  }

  draco::Encoder enc;
  enc.SetSpeedOptions(o.speed, o.speed);
  // Explicitly: at speed 10 Draco would otherwise pick the sequential coder.
  enc.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  if (o.position_bits > 0) {
    if (o.position_range > 0)
      enc.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, o.position_bits, 3, o.position_origin.data(), o.position_range);
    else
      enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, o.position_bits);
  }
  const bool values_quantized = !ints && o.value_bits > 0;
  if (values_quantized) enc.SetAttributeQuantization(draco::GeometryAttribute::GENERIC, o.value_bits);
  if (tex_id >= 0) enc.SetAttributeQuantization(draco::GeometryAttribute::TEX_COORD, p.texcoord_bits);
  int symbol_bits = std::max({o.position_bits, values_quantized ? o.value_bits : 0, tex_id >= 0 ? p.texcoord_bits : 0});
  if (ints) {
    const auto [lo, hi] = std::minmax_element(p.int_values.begin(), p.int_values.end());
    // + 1: prediction residuals reach +-span, zigzag-coded up to twice it.
    symbol_bits = std::max(symbol_bits, 1 + static_cast<int>(std::bit_width(static_cast<uint64_t>(int64_t{*hi} - int64_t{*lo}))));
  }
  if (symbol_bits > kMaxEntropyBits) enc.options().SetGlobalBool("use_built_in_attribute_compression", false);
  draco::EncoderBuffer buf;
  const draco::Status st = enc.EncodeMeshToBuffer(dm, &buf);
  if (!st.ok()) throw std::runtime_error("Draco encoding failed: " + st.error_msg_string());

  DracoEncoded out;
  out.bytes.assign(reinterpret_cast<const uint8_t*>(buf.data()), reinterpret_cast<const uint8_t*>(buf.data()) + buf.size());

  // Without decoding, when what a decoder returns is known: the faces, the point count (above),
  // and positions on the explicit grid (or unquantized), whose decoded floats the same Grid
  // arithmetic gives. Decoding the result back took about a third of a glb's encoding time.
  const bool grid_known = o.position_bits == 0 || o.position_range > 0;
  const int64_t points = want_order || (want_bounds && !grid_known) ? -1 : decoded_point_count(n, p.triangles);
  if (points > 0) {
    out.position_id = static_cast<int>(dm.attribute(pos_id)->unique_id());
    out.value_id = static_cast<int>(dm.attribute(val_id)->unique_id());
    out.texcoord_id = tex_id < 0 ? -1 : static_cast<int>(dm.attribute(tex_id)->unique_id());
    out.no_data_id = no_data_id < 0 ? -1 : static_cast<int>(dm.attribute(no_data_id)->unique_id());
    out.decoded_points = static_cast<uint32_t>(points);  // a split vertex keeps its position: same bounds
    out.decoded_faces = static_cast<uint32_t>(p.triangles.size());
    out.position_min.fill(std::numeric_limits<float>::infinity());
    out.position_max.fill(-std::numeric_limits<float>::infinity());
    if (want_bounds) {
      const Grid g(o.position_bits > 0 ? o.position_bits : 1, o.position_origin.data(), o.position_range > 0 ? o.position_range : 1.f);
      for (const auto& q : p.positions)
        for (int c = 0; c < 3; ++c) {
          float x = q[c];
          int32_t qi;
          if (o.position_bits > 0) {
            if (!g.quantize(x, c, qi)) throw std::logic_error("encode_draco: the explicit grid does not hold an input position");
            x = g.dequantize(qi, c);
          }
          out.position_min[c] = std::min(out.position_min[c], x), out.position_max[c] = std::max(out.position_max[c], x);
        }
    }
    return out;
  }

  // Decode once with the quantizations left undone: the integers are exact keys for matching, and
  // the reported parameters give the decoded floats through the same Grid arithmetic.
  draco::DecoderBuffer db;
  db.Init(buf.data(), buf.size());
  draco::Decoder dec;
  if (o.position_bits > 0) dec.SetSkipAttributeTransform(draco::GeometryAttribute::POSITION);
  if (values_quantized) dec.SetSkipAttributeTransform(draco::GeometryAttribute::GENERIC);
  auto decoded = dec.DecodeMeshFromBuffer(&db);
  if (!decoded.ok()) throw std::runtime_error("Draco cannot decode what it encoded: " + decoded.status().error_msg_string());
  const std::unique_ptr<draco::Mesh> back = std::move(decoded).value();
  const draco::PointAttribute* pos = back->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  // By unique id (kept by decoding): with a no-data attribute there are two GENERIC ones.
  const draco::PointAttribute* val = back->GetAttributeByUniqueId(dm.attribute(val_id)->unique_id());
  const draco::PointAttribute* tex = back->GetNamedAttribute(draco::GeometryAttribute::TEX_COORD);
  if (!pos || !val || (!p.texcoords.empty() && !tex)) throw std::runtime_error("Draco dropped an attribute it encoded");
  out.position_id = static_cast<int>(pos->unique_id());
  out.value_id = static_cast<int>(val->unique_id());
  out.texcoord_id = tex ? static_cast<int>(tex->unique_id()) : -1;
  if (no_data_id >= 0) {
    // Unique ids survive decoding; the attribute is looked up by the one it was given.
    const uint32_t id = dm.attribute(no_data_id)->unique_id();
    if (!back->GetAttributeByUniqueId(id)) throw std::runtime_error("Draco dropped an attribute it encoded");
    out.no_data_id = static_cast<int>(id);
  }
  out.decoded_points = back->num_points();
  out.decoded_faces = back->num_faces();

  const Transform tp = transform_of(*pos);
  const Transform tv = values_quantized ? transform_of(*val) : Transform{};
  if ((o.position_bits > 0) != tp.quantized || values_quantized != tv.quantized)
    throw std::runtime_error("Draco did not quantize as asked");
  out.position_min.fill(std::numeric_limits<float>::infinity());
  out.position_max.fill(-std::numeric_limits<float>::infinity());
  const float no_origin[3] = {0, 0, 0};
  const Grid g(tp.quantized ? tp.bits : 1, tp.quantized ? tp.min.data() : no_origin, tp.range);
  for (uint32_t pt = 0; pt < back->num_points(); ++pt) {
    float x[3];
    if (tp.quantized) {
      int32_t q[3];
      pos->GetMappedValue(draco::PointIndex(pt), q);
      for (int c = 0; c < 3; ++c) x[c] = g.dequantize(q[c], c);
    } else {
      pos->GetMappedValue(draco::PointIndex(pt), x);
    }
    for (int c = 0; c < 3; ++c) out.position_min[c] = std::min(out.position_min[c], x[c]), out.position_max[c] = std::max(out.position_max[c], x[c]);
  }
  if (want_order) out.decoded_order = match_decoded_points(p, *back, *pos, tp, *val, tv);
  return out;
}

}  // namespace detail

std::vector<uint8_t> encode_draco(const ScalarMesh& mesh, const DracoEncodeOptions& options,
                                  const std::vector<int32_t>* int_values, std::vector<uint32_t>* decoded_order) {
  const size_t n = mesh.positions.size();
  std::vector<std::array<float, 3>> positions(n);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) positions[i][c] = static_cast<float>(mesh.positions[i][c]);
  std::vector<float> values;
  if (!int_values) {
    if (mesh.values.size() != n) throw std::invalid_argument("encode_draco: values and positions differ in size");
    values.resize(n);
    for (size_t i = 0; i < n; ++i) {
      if (std::abs(mesh.values[i]) > std::numeric_limits<float>::max())
        throw InputError("value " + num(mesh.values[i]) + " at vertex " + std::to_string(i) + " does not fit a float");
      values[i] = static_cast<float>(mesh.values[i]);
    }
  } else if (int_values->size() != n) {
    throw std::invalid_argument("encode_draco: int_values and positions differ in size");
  }
  detail::DracoPayload p;
  p.positions = positions;
  p.triangles = mesh.triangles;
  p.values = values;
  if (int_values) p.int_values = *int_values;
  if (options.no_data) {
    if (options.no_data->size() != n) throw std::invalid_argument("encode_draco: no_data and positions differ in size");
    p.no_data = *options.no_data;
  }
  p.domain = mesh.domain;
  p.radius = mesh.domain == Domain::sphere ? mesh.radius : 1.0;
  detail::DracoEncoded e = detail::encode_draco_payload(p, options, decoded_order != nullptr, false);
  if (decoded_order) *decoded_order = std::move(e.decoded_order);
  return std::move(e.bytes);
}

namespace {

// Checks that every point of `a` maps to a stored value inside its buffer, so that reading any
// point's value stays in bounds whatever the file said.
bool storage_ok(const draco::PointAttribute& a, uint32_t num_points) {
  const int64_t comp = draco::DataTypeLength(a.data_type());
  if (comp <= 0 || a.num_components() == 0 || !a.buffer()) return false;
  // GetValue copies byte_stride bytes: anything but the packed size would overrun its target.
  if (a.byte_stride() != comp * a.num_components() || a.byte_offset() < 0) return false;
  const uint64_t size = a.size();
  if (size == 0 && num_points > 0) return false;
  if (size > 0 && uint64_t(a.buffer()->data_size()) < uint64_t(a.byte_offset()) + uint64_t(a.byte_stride()) * size) return false;
  if (!a.is_mapping_identity() && a.indices_map_size() < num_points) return false;
  for (uint32_t p = 0; p < num_points; ++p)
    if (a.mapped_index(draco::PointIndex(p)).value() >= size) return false;
  return true;
}

}  // namespace

DracoDecoded decode_draco(std::span<const uint8_t> bytes, const std::string& what) {
  auto error = [&](const std::string& msg) { return InputError(what + ": " + msg); };
  if (bytes.size() < 5 || std::memcmp(bytes.data(), "DRACO", 5) != 0) throw error("not Draco data (no 'DRACO' header)");
  {
    draco::DecoderBuffer header;
    header.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    const auto type = draco::Decoder::GetEncodedGeometryType(&header);
    if (!type.ok()) throw error("corrupt Draco header (" + type.status().error_msg_string() + ")");
    if (type.value() != draco::TRIANGULAR_MESH) throw error("a Draco point cloud, not a triangle mesh");
  }
  std::unique_ptr<draco::Mesh> dm;
  std::string failure;
  try {
    draco::DecoderBuffer buf;
    buf.Init(reinterpret_cast<const char*>(bytes.data()), bytes.size());
    draco::Decoder dec;
    auto r = dec.DecodeMeshFromBuffer(&buf);
    if (r.ok()) dm = std::move(r).value();
    else failure = r.status().error_msg_string();
  } catch (const std::bad_alloc&) {
    failure = "its counts need more memory than there is";  // a corrupt count; Draco allocates before reading
  } catch (const std::length_error&) {
    failure = "its counts are impossibly large";
  }
  if (!dm) throw error("corrupt or truncated Draco data (" + (failure.empty() ? std::string("no mesh") : failure) + ")");

  const uint32_t np = dm->num_points();
  if (dm->num_faces() == 0 || np == 0) throw error("the Draco mesh has no triangles");
  const draco::PointAttribute* pos = dm->GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (!pos) throw error("the Draco mesh has no POSITION attribute");
  if (pos->num_components() != 3) throw error("the Draco POSITION attribute has " + std::to_string(pos->num_components()) + " components, not 3");
  int val_id = -1;
  for (int a = 0; a < dm->num_attributes(); ++a) {
    const draco::PointAttribute* att = dm->attribute(a);
    if (att && att->attribute_type() == draco::GeometryAttribute::GENERIC && att->num_components() == 1) {
      val_id = a;
      break;
    }
  }
  if (val_id < 0) throw error("the Draco mesh has no scalar (a GENERIC attribute with 1 component)");
  const draco::PointAttribute* val = dm->attribute(val_id);
  if (!storage_ok(*pos, np)) throw error("corrupt Draco POSITION attribute (values out of bounds)");
  if (!storage_ok(*val, np)) throw error("corrupt Draco value attribute (values out of bounds)");

  DracoDecoded out;
  ScalarMesh& m = out.mesh;
  m.positions.resize(np);
  m.values.resize(np);
  const bool ints = val->data_type() == draco::DT_INT32;
  if (ints) out.int_values.resize(np);
  for (uint32_t p = 0; p < np; ++p) {
    const draco::PointIndex pi(p);
    if (!pos->ConvertValue<double>(pos->mapped_index(pi), 3, m.positions[p].data())) throw error("unreadable Draco position " + std::to_string(p));
    for (double x : m.positions[p])
      if (!std::isfinite(x)) throw error("Draco position " + std::to_string(p) + " is not finite");
    if (ints) {
      val->GetMappedValue(pi, &out.int_values[p]);
      m.values[p] = out.int_values[p];
    } else if (!val->ConvertValue<double>(val->mapped_index(pi), 1, &m.values[p])) {
      throw error("unreadable Draco value " + std::to_string(p));
    }
    if (!std::isfinite(m.values[p])) throw error("Draco value " + std::to_string(p) + " is not finite");
  }
  m.triangles.resize(dm->num_faces());
  for (uint32_t f = 0; f < dm->num_faces(); ++f) {
    const draco::Mesh::Face& face = dm->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      if (face[k].value() >= np) throw error("Draco face " + std::to_string(f) + " has a vertex index out of range");
      m.triangles[f][k] = face[k].value();
    }
    const Triangle& t = m.triangles[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) throw error("Draco face " + std::to_string(f) + " repeats a vertex");
  }

  if (const draco::AttributeMetadata* am = dm->GetAttributeMetadataByAttributeId(val_id)) {
    am->GetEntryString("name", &out.value_name);
    am->GetEntryString("units", &out.units);
  }
  std::string domain;
  double radius = 1;
  bool has_radius = false;
  if (const draco::GeometryMetadata* gm = dm->GetMetadata()) {
    gm->GetEntryString(kDomainKey, &domain);
    has_radius = gm->GetEntryDouble(kRadiusKey, &radius);
  }
  if (domain == "sphere") m.domain = Domain::sphere;
  else if (domain == "plane") m.domain = Domain::plane;
  else if (!domain.empty()) throw error("unknown lodglobe_domain '" + domain + "' (expected sphere or plane)");
  else {
    // 0.01 covers a unit sphere quantized by Draco down to 8 bits (|error| <= sqrt(3)/2 * 2/255).
    const bool unit = std::all_of(m.positions.begin(), m.positions.end(), [](const Vec3& q) {
      return std::abs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]) - 1) <= 0.01;
    });
    m.domain = unit ? Domain::sphere : Domain::plane;
  }
  if (m.domain == Domain::sphere) {
    if (has_radius && !(radius > 0 && std::isfinite(radius))) throw error("lodglobe_radius " + num(radius) + " is not a positive radius");
    m.radius = has_radius ? radius : 1.0;
  } else {
    m.radius = 1;
    const double z0 = m.positions[0][2];
    if (std::all_of(m.positions.begin(), m.positions.end(), [&](const Vec3& q) { return q[2] == z0; }))
      for (Vec3& q : m.positions) q[2] = 0;
  }
  return out;
}

std::vector<Vec3> snap_to_draco_grid(std::span<const Vec3> positions, int bits, const std::array<float, 3>& origin, float range) {
  check_grid(bits, origin, range);
  const Grid g(bits, origin.data(), range);
  std::vector<Vec3> out(positions.size());
  for (size_t i = 0; i < positions.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double x = positions[i][c];
      if (!(std::abs(x) <= std::numeric_limits<float>::max())) throw InputError("position " + std::to_string(i) + " is not finite or does not fit a float");
      // Draco stores float(x) and a decoder returns s = dequantize(quantize(float(x))). Encoding s
      // again gives s back only if quantize(s) is the same integer, which fails when the grid is
      // nearly as fine as float's spacing; so take, among the nearest grid points, the nearest one
      // that is such a fixed point.
      const float fx = static_cast<float>(x);
      int32_t q0;
      if (!g.quantize(fx, c, q0))
        throw InputError("position " + std::to_string(i) + " coordinate " + std::to_string(c) + " (" + num(x) +
                         ") lies outside the Draco grid [" + num(origin[c]) + ", " + num(double(origin[c]) + range) + "]");
      bool found = false;
      float f = 0;
      for (int32_t dq : {0, -1, 1, -2, 2}) {
        const int32_t q = q0 + dq;
        int32_t back;
        if (q < 0 || q > g.max_q() + 1) continue;
        const float s = g.dequantize(q, c);
        if (!g.quantize(s, c, back) || back != q) continue;
        if (!found || std::abs(double(s) - x) < std::abs(double(f) - x)) f = s, found = true;
      }
      if (!found) throw InputError("a " + std::to_string(bits) + "-bit Draco grid of range " + num(range) + " is finer than float resolution; use fewer bits");
      out[i][c] = f;
    }
  return out;
}

}  // namespace lodglobe
