// glTF 2.0 binary (.glb) of a ScalarMesh, with or without KHR_draco_mesh_compression.
#include "gltf.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>

#include <zlib.h>

#include "draco_payload.hpp"
#include "start_task.hpp"
#include "json_writer.hpp"

namespace lodglobe::detail {
namespace {

// glTF constants (the spec's numeric enums).
constexpr int kFloat = 5126, kUnsignedByte = 5121, kUnsignedShort = 5123, kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963, kTriangles = 4;

struct Stop {
  double at;
  double r, g, b;  // sRGB 0..255
};
// Sea from the shore (light) to the deepest value (navy); land from the shore (green) through tan and
// brown to the highest value (white): the usual hypsometric reading, with the break at 0.
constexpr Stop kSea[] = {{0.0, 198, 236, 255}, {0.3, 110, 180, 230}, {0.7, 35, 95, 175}, {1.0, 10, 30, 90}};
constexpr Stop kLand[] = {{0.0, 40, 130, 60}, {0.2, 120, 170, 80}, {0.45, 220, 200, 130}, {0.7, 150, 100, 60}, {1.0, 255, 255, 255}};

template <size_t N>
std::array<double, 3> ramp(const Stop (&stops)[N], double t) {
  t = std::clamp(t, 0.0, 1.0);
  size_t k = 1;
  while (k + 1 < N && stops[k].at < t) ++k;
  const Stop& a = stops[k - 1];
  const Stop& b = stops[k];
  const double u = (t - a.at) / (b.at - a.at);
  return {a.r + u * (b.r - a.r), a.g + u * (b.g - a.g), a.b + u * (b.b - a.b)};
}

// The colour map as a texture: kRampTexels sRGB texels over [vmin, vmax], sampled with TEXCOORD_0
// u = (value - vmin) / (vmax - vmin). A texture instead of per-vertex colours: the colour is looked
// up per fragment, so the coastline's jump at 0 stays within one texel (range / 1024) inside a
// triangle instead of blending sea into land across it, and Draco codes one quantized coordinate
// per vertex (12 bits) instead of four 16-bit channels: ETOPO5 level 8 at 99,975 vertices, 1.45 MB
// with vertex colours, 0.89 MB with the texture, and 8-9 ms less to encode (bench_mesh_steps).
constexpr int kRampTexels = 1024;

void put_be32(std::vector<uint8_t>& out, uint32_t v) {
  for (int k = 3; k >= 0; --k) out.push_back(static_cast<uint8_t>(v >> (8 * k)));
}

void png_chunk(std::vector<uint8_t>& out, const char type[4], const std::vector<uint8_t>& data) {
  put_be32(out, static_cast<uint32_t>(data.size()));
  const size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_be32(out, static_cast<uint32_t>(::crc32(0, out.data() + at, static_cast<uInt>(out.size() - at))));
}

// A one-row 8-bit RGB PNG, its pixels deflated by zlib (as the server's gzip is).
std::vector<uint8_t> png_rgb_row(const std::vector<std::array<uint8_t, 3>>& row) {
  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  std::vector<uint8_t> ihdr;
  put_be32(ihdr, static_cast<uint32_t>(row.size()));
  put_be32(ihdr, 1);
  for (uint8_t b : {8, 2, 0, 0, 0}) ihdr.push_back(b);  // 8 bits, truecolour, deflate, no filter, no interlace
  png_chunk(out, "IHDR", ihdr);
  std::vector<uint8_t> raw = {0};  // the row's filter type: none
  for (const auto& c : row) raw.insert(raw.end(), c.begin(), c.end());
  uLongf size = ::compressBound(static_cast<uLong>(raw.size()));
  std::vector<uint8_t> z(size);
  if (::compress2(z.data(), &size, raw.data(), static_cast<uLong>(raw.size()), 9) != Z_OK)
    throw std::runtime_error("glTF: zlib could not compress the colour ramp");
  z.resize(size);
  png_chunk(out, "IDAT", z);
  png_chunk(out, "IEND", {});
  return out;
}

void put_u32(std::vector<uint8_t>& out, uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<uint8_t>(v >> (8 * k)));
}

// Little-endian bytes of a trivially copyable array, independent of the host's byte order.
template <class T>
void append_le(std::vector<uint8_t>& out, const T* data, size_t count) {
  static_assert(sizeof(T) == 2 || sizeof(T) == 4);
  for (size_t i = 0; i < count; ++i) {
    uint32_t bits = 0;
    if constexpr (sizeof(T) == 4) std::memcpy(&bits, &data[i], 4);
    else {
      uint16_t b16;
      std::memcpy(&b16, &data[i], 2);
      bits = b16;
    }
    for (size_t k = 0; k < sizeof(T); ++k) out.push_back(static_cast<uint8_t>(bits >> (8 * k)));
  }
}

void pad4(std::vector<uint8_t>& v, uint8_t fill) {
  while (v.size() % 4) v.push_back(fill);
}

// One primitive of a split glb: its triangles, renumbered into its own vertices (ascending ids of
// the whole mesh).
struct GlbPart {
  std::vector<uint32_t> vertices;
  std::vector<Triangle> triangles;
};

// A glb is split into 2 or 4 parts of at least 50,000 triangles each (a 100k-vertex sphere mesh:
// 2; level 8's 1.3 M triangles: 4, the most). Fixed by the mesh alone, so the bytes do not depend
// on the machine.
constexpr size_t kGlbPartTriangles = 50000;
constexpr int kGlbMaxParts = 4;

// Median cuts: the triangles' centroids split at the median along the longest side of their box,
// then each half again, so each part is one compact patch (Draco codes a patch as well as the
// whole). Ties are broken by triangle index, so the split is deterministic.
void split_triangles(const std::vector<std::array<float, 3>>& pos, std::span<const Triangle> tris, std::vector<uint32_t>& ids,
                     size_t first, size_t last, int parts, std::vector<std::pair<size_t, size_t>>& out) {
  if (parts <= 1) {
    out.push_back({first, last});
    return;
  }
  auto centroid = [&](uint32_t t, int c) { return pos[tris[t][0]][c] + pos[tris[t][1]][c] + pos[tris[t][2]][c]; };
  std::array<float, 3> lo, hi;
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (size_t i = first; i < last; ++i)
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], centroid(ids[i], c)), hi[c] = std::max(hi[c], centroid(ids[i], c));
  int axis = 0;
  for (int c = 1; c < 3; ++c)
    if (hi[c] - lo[c] > hi[axis] - lo[axis]) axis = c;
  // The median by (centroid, index) pairs, computed once each rather than in every comparison.
  std::vector<std::pair<float, uint32_t>> keyed(last - first);
  for (size_t i = first; i < last; ++i) keyed[i - first] = {centroid(ids[i], axis), ids[i]};
  const size_t half = keyed.size() / 2;
  std::nth_element(keyed.begin(), keyed.begin() + ptrdiff_t(half), keyed.end());
  for (size_t i = first; i < last; ++i) ids[i] = keyed[i - first].second;
  const size_t mid = first + half;
  split_triangles(pos, tris, ids, first, mid, parts / 2, out);
  split_triangles(pos, tris, ids, mid, last, parts / 2, out);
}

// The split of a mesh's triangles into parts: part i is the triangles ids[ranges[i]] (ids is empty
// for one part, the whole mesh). A part is made (sorted, renumbered) by whoever encodes it, in its
// own thread.
struct GlbSplit {
  std::vector<uint32_t> ids;
  std::vector<std::pair<size_t, size_t>> ranges;
  size_t parts() const { return ranges.size(); }

  // Part p of several (a single part is the mesh itself).
  GlbPart part(size_t p, size_t vertices, std::span<const Triangle> tris) const {
    GlbPart out;
    // Triangles in their original order, vertices ascending: the part reads like the whole mesh.
    std::vector<uint32_t> mine(ids.begin() + ptrdiff_t(ranges[p].first), ids.begin() + ptrdiff_t(ranges[p].second));
    std::sort(mine.begin(), mine.end());
    std::vector<uint32_t> local(vertices, UINT32_MAX);
    for (uint32_t t : mine)
      for (uint32_t v : tris[t]) local[v] = 0;
    for (uint32_t v = 0; v < vertices; ++v)
      if (local[v] == 0) {
        local[v] = uint32_t(out.vertices.size());
        out.vertices.push_back(v);
      }
    out.triangles.reserve(mine.size());
    for (uint32_t t : mine) out.triangles.push_back({local[tris[t][0]], local[tris[t][1]], local[tris[t][2]]});
    return out;
  }
};

GlbSplit split_for_glb(const std::vector<std::array<float, 3>>& pos, std::span<const Triangle> tris) {
  int parts = 1;
  while (parts < kGlbMaxParts && tris.size() / size_t(2 * parts) >= kGlbPartTriangles) parts *= 2;
  GlbSplit s;
  if (parts == 1) {
    s.ranges.push_back({0, tris.size()});
    return s;
  }
  s.ids.resize(tris.size());
  for (uint32_t t = 0; t < s.ids.size(); ++t) s.ids[t] = t;
  split_triangles(pos, tris, s.ids, 0, s.ids.size(), parts, s.ranges);
  return s;
}

}  // namespace

std::array<double, 3> topo_srgb(double value, double vmin, double vmax) {
  return value <= 0 ? ramp(kSea, vmin < 0 ? value / vmin : 0.0) : ramp(kLand, value / vmax);
}

std::vector<uint8_t> encode_glb(const ScalarMesh& m, const MeshFormatOptions& o, bool draco, std::span<const uint8_t> no_data) {
  const size_t n = m.positions.size();
  if (m.values.size() != n) throw std::invalid_argument("encode_glb: values and positions differ in size");
  for (const Triangle& t : m.triangles)
    if (t[0] >= n || t[1] >= n || t[2] >= n) throw std::invalid_argument("encode_glb: triangle index out of range");
  if (m.domain == Domain::sphere && !(m.radius > 0 && std::isfinite(m.radius)))
    throw std::invalid_argument("encode_glb: a sphere mesh needs a positive radius");
  if (n == 0 || m.triangles.empty()) throw InputError("glTF: cannot write a mesh without triangles");
  if (n > std::numeric_limits<uint32_t>::max()) throw InputError("glTF: too many vertices");

  // glTF is +Y up: (x, y, z) -> (x, z, -y) is a rotation, so orientation (CCW from outside) is kept.
  const double scale = m.domain == Domain::sphere ? m.radius : 1.0;
  std::vector<std::array<float, 3>> pos(n);
  std::vector<float> val(n);
  for (size_t i = 0; i < n; ++i) {
    const Vec3& p = m.positions[i];
    pos[i] = {static_cast<float>(p[0] * scale), static_cast<float>(p[2] * scale), static_cast<float>(-p[1] * scale)};
    for (float x : pos[i])
      if (!std::isfinite(x)) throw InputError("glTF: position " + std::to_string(i) + " is not finite or does not fit a float");
    if (!(std::abs(m.values[i]) <= std::numeric_limits<float>::max()))
      throw InputError("glTF: value at vertex " + std::to_string(i) + " is not finite or does not fit a float");
    val[i] = static_cast<float>(m.values[i]);
  }
  const auto [lo, hi] = std::minmax_element(m.values.begin(), m.values.end());
  const double vmin = *lo, vmax = *hi;
  // _NO_DATA (UNSIGNED_BYTE, 1 where the source grid had no data): the flags of the JSON list and
  // the PLY property (no_data_flags, from encode_mesh).
  if (!no_data.empty() && no_data.size() != n) throw std::invalid_argument("encode_glb: no_data and positions differ in size");
  const bool with_no_data = !no_data.empty();
  // Accessors per primitive: POSITION, TEXCOORD_0, _VALUE, indices and maybe _NO_DATA, in this order.
  const size_t per_primitive = with_no_data ? 5 : 4;
  // TEXCOORD_0: u runs over the values' range (v is the texture's one row); a constant field sits
  // in the middle of the ramp.
  const double span = vmax - vmin;
  auto texcoord = [&](size_t i) {
    return std::array<float, 2>{span > 0 ? static_cast<float>((m.values[i] - vmin) / span) : 0.5f, 0.5f};
  };
  // The positions' box: the raw POSITION accessor's bounds, and the Draco grid.
  std::array<float, 3> pmin, pmax;
  pmin.fill(std::numeric_limits<float>::infinity());
  pmax.fill(-std::numeric_limits<float>::infinity());
  for (const auto& p : pos)
    for (int c = 0; c < 3; ++c) pmin[c] = std::min(pmin[c], p[c]), pmax[c] = std::max(pmax[c], p[c]);

  // Buffer views and accessors, written into the JSON below.
  struct View {
    size_t offset, length;
    int target;  // 0: none (the Draco data is no vertex or index buffer)
    size_t stride = 0;  // byteStride when not 0
  };
  struct Accessor {
    int view;  // -1: none (Draco: filled by the decoder)
    int component;
    bool normalized;
    size_t count;
    const char* type;
    bool bounds;
    std::array<float, 3> min, max;
  };
  std::vector<View> views;
  std::vector<Accessor> acc;  // per primitive: POSITION, TEXCOORD_0, _VALUE, indices[, _NO_DATA]
  std::vector<uint8_t> bin;
  struct DracoIds {
    int position, texcoord, value, no_data;  // Draco's unique attribute ids, per primitive
  };
  std::vector<DracoIds> draco_ids;

  if (!draco) {
    std::vector<std::array<float, 2>> tex(n);
    for (size_t i = 0; i < n; ++i) tex[i] = texcoord(i);
    auto view = [&](size_t offset, int target) {
      views.push_back({offset, bin.size() - offset, target});
      return static_cast<int>(views.size() - 1);
    };
    // Each view starts 4-aligned: 12 n, 8 n and 4 n bytes keep it so, the indices are padded last.
    size_t at = bin.size();
    append_le(bin, &pos[0][0], 3 * n);
    acc.push_back({view(at, kArrayBuffer), kFloat, false, n, "VEC3", true, pmin, pmax});
    at = bin.size();
    append_le(bin, &tex[0][0], 2 * n);
    acc.push_back({view(at, kArrayBuffer), kFloat, false, n, "VEC2", false, {}, {}});
    at = bin.size();
    append_le(bin, val.data(), n);
    acc.push_back({view(at, kArrayBuffer), kFloat, false, n, "SCALAR", false, {}, {}});
    at = bin.size();
    // 16-bit indices while they fit; 65535 is excluded, it is the primitive-restart value.
    const bool small = n <= 65535;
    if (small) {
      std::vector<uint16_t> idx;
      idx.reserve(3 * m.triangles.size());
      for (const Triangle& t : m.triangles)
        for (uint32_t v : t) idx.push_back(static_cast<uint16_t>(v));
      append_le(bin, idx.data(), idx.size());
    } else {
      append_le(bin, &m.triangles[0][0], 3 * m.triangles.size());
    }
    acc.push_back({view(at, kElementArrayBuffer), small ? kUnsignedShort : kUnsignedInt, false, 3 * m.triangles.size(), "SCALAR", false, {}, {}});
    pad4(bin, 0);
    if (with_no_data) {
      // glTF aligns each vertex attribute element to 4 bytes: one flag byte in each 4-byte stride.
      at = bin.size();
      for (uint8_t f : no_data) bin.insert(bin.end(), {f, 0, 0, 0});
      const int v = view(at, kArrayBuffer);
      views[size_t(v)].stride = 4;
      acc.push_back({v, kUnsignedByte, false, n, "SCALAR", false, {}, {}});
    }
  } else {
    // Large meshes are split into parts encoded at the same time, one primitive each (Draco's
    // encoder is single-threaded, and it is most of a /mesh request's time). All parts share one
    // explicit quantization grid, the whole mesh's box as Draco would choose it, so a vertex on a
    // seam decodes to the same float in both parts and the surface stays closed.
    float range = 0;
    for (int c = 0; c < 3; ++c) range = std::max(range, pmax[c] - pmin[c]);
    DracoEncodeOptions d;
    d.position_bits = o.position_bits;
    if (o.position_bits > 0) d.position_origin = pmin, d.position_range = range > 0 ? range : 1.f;
    d.value_bits = o.value_bits;
    d.speed = o.draco_speed;

    const GlbSplit split = split_for_glb(pos, m.triangles);
    std::vector<DracoEncoded> enc(split.parts());
    auto encode_part = [&](size_t i) {
      // Everything per vertex happens here, in the part's own thread.
      // One part is the whole mesh as it is; a part of several gets its own vertices.
      const bool whole = split.parts() == 1;
      const GlbPart part = whole ? GlbPart{} : split.part(i, n, m.triangles);
      std::vector<std::array<float, 3>> ppos;
      std::vector<float> pval;
      std::vector<uint8_t> pnodata;
      std::vector<std::array<float, 2>> ptex(whole ? n : part.vertices.size());
      if (whole) {
        for (size_t v = 0; v < n; ++v) ptex[v] = texcoord(v);
      } else {
        ppos.reserve(part.vertices.size()), pval.reserve(part.vertices.size());
        for (size_t j = 0; j < part.vertices.size(); ++j) {
          const uint32_t v = part.vertices[j];
          ppos.push_back(pos[v]), pval.push_back(val[v]), ptex[j] = texcoord(v);
          if (with_no_data) pnodata.push_back(no_data[v]);
        }
      }
      DracoPayload p;
      p.positions = whole ? std::span<const std::array<float, 3>>(pos) : std::span<const std::array<float, 3>>(ppos);
      p.triangles = whole ? m.triangles : std::span<const Triangle>(part.triangles);
      p.values = whole ? std::span<const float>(val) : std::span<const float>(pval);
      p.texcoords = ptex;
      if (with_no_data) p.no_data = whole ? std::span<const uint8_t>(no_data) : std::span<const uint8_t>(pnodata);
      p.lodglobe_metadata = false;  // glTF carries it in extras
      enc[i] = encode_draco_payload(p, d, false, true);
    };
    {
      std::vector<std::future<void>> others;
      for (size_t i = 1; i < split.parts(); ++i) others.push_back(start_task([&encode_part, i] { encode_part(i); }));
      encode_part(0);
      for (auto& f : others) f.get();  // rethrows a part's exception
    }
    for (const DracoEncoded& e : enc) {
      const size_t at = bin.size();
      bin.insert(bin.end(), e.bytes.begin(), e.bytes.end());
      views.push_back({at, e.bytes.size(), 0});
      pad4(bin, 0);  // Draco's data needs no alignment, but the next view and the chunk do
      // The accessors describe what the decoder returns, without views.
      const size_t count = e.decoded_points;
      acc.push_back({-1, kFloat, false, count, "VEC3", true, e.position_min, e.position_max});
      acc.push_back({-1, kFloat, false, count, "VEC2", false, {}, {}});
      acc.push_back({-1, kFloat, false, count, "SCALAR", false, {}, {}});
      acc.push_back({-1, count <= 65535 ? kUnsignedShort : kUnsignedInt, false, 3 * size_t{e.decoded_faces}, "SCALAR", false, {}, {}});
      if (with_no_data) acc.push_back({-1, kUnsignedByte, false, count, "SCALAR", false, {}, {}});
      draco_ids.push_back({e.position_id, e.texcoord_id, e.value_id, e.no_data_id});
    }
  }

  // The colour ramp's image, last in the buffer.
  int image_view;
  {
    std::vector<std::array<uint8_t, 3>> row(kRampTexels);
    for (int i = 0; i < kRampTexels; ++i) {
      const std::array<double, 3> c = topo_srgb(vmin + span * (i + 0.5) / kRampTexels, vmin, vmax);
      for (int k = 0; k < 3; ++k) row[size_t(i)][size_t(k)] = static_cast<uint8_t>(std::lround(std::clamp(c[size_t(k)], 0.0, 255.0)));
    }
    const std::vector<uint8_t> png = png_rgb_row(row);
    const size_t at = bin.size();
    bin.insert(bin.end(), png.begin(), png.end());
    views.push_back({at, png.size(), 0});
    image_view = static_cast<int>(views.size() - 1);
    pad4(bin, 0);
  }

  constexpr const char* kDraco = "KHR_draco_mesh_compression";
  JsonWriter w;
  w.begin_object();
  w.key("asset").begin_object().field("version", "2.0").field("generator", "lodglobe").end_object();
  if (draco) {
    w.key("extensionsUsed").begin_array().value(kDraco).end_array();
    w.key("extensionsRequired").begin_array().value(kDraco).end_array();
  }
  w.field("scene", 0);
  w.key("scenes").begin_array().begin_object().key("nodes").begin_array().value(0).end_array().end_object().end_array();
  w.key("nodes").begin_array().begin_object().field("mesh", 0).field("name", o.value_name).end_object().end_array();
  // Non-metallic: glTF's default material is fully metallic, which renders black without an environment.
  w.key("materials").begin_array().begin_object().field("name", "lodglobe").key("pbrMetallicRoughness").begin_object();
  w.key("baseColorFactor").begin_array().value(1).value(1).value(1).value(1).end_array();
  w.key("baseColorTexture").begin_object().field("index", 0).end_object();
  w.field("metallicFactor", 0).field("roughnessFactor", 1).end_object().end_object().end_array();
  constexpr int kLinear = 9729, kClampToEdge = 33071;
  w.key("textures").begin_array().begin_object().field("sampler", 0).field("source", 0).end_object().end_array();
  w.key("samplers").begin_array().begin_object().field("magFilter", kLinear).field("minFilter", kLinear);
  w.field("wrapS", kClampToEdge).field("wrapT", kClampToEdge).end_object().end_array();
  w.key("images").begin_array().begin_object().field("bufferView", image_view).field("mimeType", "image/png").end_object().end_array();

  w.key("meshes").begin_array().begin_object().field("name", o.value_name);
  w.key("primitives").begin_array();
  for (size_t i = 0; i < acc.size() / per_primitive; ++i) {
    const int a = static_cast<int>(per_primitive * i);
    w.begin_object();
    w.key("attributes").begin_object().field("POSITION", a).field("TEXCOORD_0", a + 1).field("_VALUE", a + 2);
    if (with_no_data) w.field("_NO_DATA", a + 4);
    w.end_object();
    w.field("indices", a + 3).field("mode", kTriangles).field("material", 0);
    if (draco) {
      const DracoIds& e = draco_ids[i];
      w.key("extensions").begin_object().key(kDraco).begin_object().field("bufferView", static_cast<int>(i));
      w.key("attributes").begin_object().field("POSITION", e.position).field("TEXCOORD_0", e.texcoord).field("_VALUE", e.value);
      if (with_no_data) w.field("_NO_DATA", e.no_data);
      w.end_object();
      w.end_object().end_object();
    }
    w.end_object();
  }
  w.end_array();
  w.key("extras").begin_object();
  w.field("domain", to_string(m.domain)).field("radius", m.domain == Domain::sphere ? m.radius : 1.0);
  w.field("value_name", o.value_name).field("units", o.units).field("value_min", vmin).field("value_max", vmax);
  w.field("frame", "glTF +Y up: lodglobe (x, y, z) is written (x, z, -y)");
  w.field("position_units", m.domain == Domain::sphere && m.radius != 1 ? "m" : "as the mesh");
  if (with_no_data) w.field("no_data", "_NO_DATA is 1 where the source grid had no data: _VALUE was filled in there");
  w.end_object();
  w.end_object().end_array();

  w.key("accessors").begin_array();
  for (const Accessor& a : acc) {
    w.begin_object();
    if (a.view >= 0) w.field("bufferView", a.view);
    w.field("componentType", a.component);
    if (a.normalized) w.field("normalized", true);
    w.field("count", uint64_t{a.count}).field("type", a.type);
    if (a.bounds) {
      // Written as doubles: the shortest text of a float's exact value, so the bounds equal the data.
      w.key("min").begin_array().value(double(a.min[0])).value(double(a.min[1])).value(double(a.min[2])).end_array();
      w.key("max").begin_array().value(double(a.max[0])).value(double(a.max[1])).value(double(a.max[2])).end_array();
    }
    w.end_object();
  }
  w.end_array();
  w.key("bufferViews").begin_array();
  for (const View& v : views) {
    w.begin_object().field("buffer", 0).field("byteOffset", uint64_t{v.offset}).field("byteLength", uint64_t{v.length});
    if (v.stride) w.field("byteStride", uint64_t{v.stride});
    if (v.target) w.field("target", v.target);
    w.end_object();
  }
  w.end_array();
  w.key("buffers").begin_array().begin_object().field("byteLength", uint64_t{bin.size()}).end_object().end_array();
  w.end_object();

  std::string& text = w.text();
  while (text.size() % 4) text.push_back(' ');  // the JSON chunk is padded with spaces
  const size_t total = 12 + 8 + text.size() + 8 + bin.size();
  if (total > std::numeric_limits<uint32_t>::max()) throw InputError("glTF: the mesh is too large for one glb (over 4 GiB)");
  std::vector<uint8_t> out;
  out.reserve(total);
  put_u32(out, 0x46546C67);  // "glTF"
  put_u32(out, 2);
  put_u32(out, static_cast<uint32_t>(total));
  put_u32(out, static_cast<uint32_t>(text.size()));
  put_u32(out, 0x4E4F534A);  // "JSON"
  out.insert(out.end(), text.begin(), text.end());
  put_u32(out, static_cast<uint32_t>(bin.size()));
  put_u32(out, 0x004E4942);  // "BIN\0"
  out.insert(out.end(), bin.begin(), bin.end());
  return out;
}

}  // namespace lodglobe::detail
