// GTX grids (NOAA VDatum's binary grid, the format PROJ used for geoid models up to PROJ 7 and the
// one Debian's proj-data ships EGM96 in: /usr/share/proj/egm96_15.gtx).
//
// Layout, all big-endian: a 40-byte header of four doubles and two 32-bit integers
//   latitude of the southernmost row, longitude of the westernmost column, latitude step,
//   longitude step (degrees), rows, columns
// then rows x columns float32 values, row by row from the south, each row from the west. The
// values are heights in metres (for a geoid model, the geoid above the ellipsoid); -88.8888 marks
// a node without data. There is no magic number, so the file is recognised by its name (.gtx) and
// everything the header says is checked against the file before anything is allocated.
#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "grid_layout.hpp"
#include "lodglobe/grid.hpp"

namespace lodglobe {
namespace {

using namespace grid_detail;

constexpr size_t kHeaderBytes = 40;
// Rows are read in blocks of about this many values.
constexpr size_t kBlockValues = size_t{1} << 22;
// VDatum's no-data value, as the float32 the file stores.
const float kGtxNoData = -88.8888f;

uint64_t big_endian(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = v << 8 | p[i];
  return v;
}
double be_double(const unsigned char* p) { return std::bit_cast<double>(big_endian(p, 8)); }
int32_t be_int32(const unsigned char* p) { return std::bit_cast<int32_t>(static_cast<uint32_t>(big_endian(p, 4))); }
float be_float(const unsigned char* p) { return std::bit_cast<float>(static_cast<uint32_t>(big_endian(p, 4))); }

}  // namespace

bool is_gtx_path(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".gtx";
}

LatLonGrid read_gtx_grid(const GridSpec& spec, const MissingPolicy& policy) {
  const std::string& path = spec.path;
  const std::string file = "'" + path + "'";
  if (!spec.variable.empty() || !spec.index.empty())
    throw InputError(file + " is a GTX grid, which holds one field and no other dimensions; give the file alone "
                     "(drop the ':" + spec.variable + (spec.index.empty() ? "" : ":...") + "' part)");
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError("cannot open " + file + ": no such file");
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError("cannot open " + file + ": not a regular file");
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError("cannot open " + file + ": " + ec.message());
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + file + ": " + std::strerror(errno));
  if (size < kHeaderBytes)
    throw InputError(file + " has " + std::to_string(size) + " bytes, fewer than a GTX header's 40; is it a GTX grid?");

  std::array<unsigned char, kHeaderBytes> h{};
  in.read(reinterpret_cast<char*>(h.data()), kHeaderBytes);
  if (!in) throw InputError("reading the header of " + file + " failed");
  const double lat0 = be_double(&h[0]), lon0 = be_double(&h[8]), dlat = be_double(&h[16]), dlon = be_double(&h[24]);
  const int32_t rows_i = be_int32(&h[32]), cols_i = be_int32(&h[36]);
  const std::string header = file + ": GTX header (south " + fmt(lat0) + ", west " + fmt(lon0) + ", steps " + fmt(dlat) +
                             " x " + fmt(dlon) + " degrees, " + std::to_string(rows_i) + " rows x " + std::to_string(cols_i) +
                             " columns)";
  if (!std::isfinite(lat0) || !std::isfinite(lon0) || !std::isfinite(dlat) || !std::isfinite(dlon))
    throw InputError(header + " has a non-finite number; the file is damaged or not a GTX grid");
  if (rows_i < 2 || cols_i < 2)
    throw InputError(header + ": a grid needs at least 2 rows and 2 columns; the file is damaged or not a GTX grid");
  if (!(dlat > 0) || !(dlon > 0))
    throw InputError(header + ": the steps must be positive; the file is damaged or not a GTX grid");
  const uint64_t rows = uint64_t(rows_i), cols = uint64_t(cols_i);
  if (rows * cols > kMaxCells)
    throw InputError(header + " is too large (limit " + std::to_string(kMaxCells) + " cells); coarsen the data first");
  const double lat1 = lat0 + double(rows - 1) * dlat;
  if (lat0 < -90.0 - 1e-6 || lat1 > 90.0 + 1e-6)
    throw InputError(header + ": its rows reach " + fmt(lat0) + " .. " + fmt(lat1) + " degrees, outside [-90, 90]");
  const uint64_t need = kHeaderBytes + 4 * rows * cols;
  if (size != need)
    throw InputError(header + " describes " + std::to_string(need) + " bytes but the file has " + std::to_string(size) +
                     (size < need ? "; the file is truncated, copy it again" : "; the file is damaged or not a GTX grid"));

  LatLonGrid g;
  g.path = path;
  // Move-assigned: assigning a short literal trips GCC 12's -Wrestrict false positive here.
  g.variable = std::string("height");
  g.units = std::string("m");
  g.long_name = std::string("geoid height above the ellipsoid");
  g.lat.resize(rows);
  for (size_t r = 0; r < rows; ++r) g.lat[r] = std::clamp(lat0 + double(r) * dlat, -90.0, 90.0);
  // A step too small for doubles at these latitudes gives rows at the same latitude (found by
  // fuzz_grid_gtx): the sampling would divide by their zero spacing.
  (void)ascending_order(g.lat, "the latitudes of " + header);
  std::vector<double> raw_lon(cols);
  for (size_t c = 0; c < cols; ++c) raw_lon[c] = lon0 + double(c) * dlon;
  const LonLayout lon = arrange_lon(raw_lon, "the longitudes of " + header);
  g.lon = lon.lon;
  g.global_lon = lon.global;

  // Rows come from the south as the layout wants them; columns go through the layout's rotation
  // (EGM96 starts at -180: its column 720 is longitude 0).
  const size_t out_cols = g.lon.size();
  g.data.assign(rows * out_cols, 0.0f);
  const size_t block = std::max<size_t>(1, kBlockValues / cols);
  std::vector<unsigned char> buf;
  size_t missing = 0;
  for (size_t r0 = 0; r0 < rows; r0 += block) {
    const size_t k = std::min<size_t>(block, rows - r0);
    buf.resize(k * cols * 4);
    in.read(reinterpret_cast<char*>(buf.data()), std::streamsize(buf.size()));
    if (!in) throw InputError("reading rows " + std::to_string(r0) + ".." + std::to_string(r0 + k - 1) + " of " + file + " failed");
    for (size_t i = 0; i < k; ++i) {
      float* out = &g.data[(r0 + i) * out_cols];
      const unsigned char* row = &buf[i * cols * 4];
      for (size_t c = 0; c < out_cols; ++c) {
        float v = be_float(row + 4 * lon.src[c]);
        if (v == kGtxNoData || !std::isfinite(v)) v = NAN, ++missing;
        out[c] = v;
      }
    }
  }
  finish_grid(g, missing, policy, file, " (-88.8888, GTX's no-data value, or not finite)");
  return g;
}

}  // namespace lodglobe
