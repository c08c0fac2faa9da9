#include "lodglobe/validity_mask.hpp"

#include <algorithm>
#include <cmath>

#include "grid_layout.hpp"

namespace lodglobe {

namespace {

using grid_detail::nearest_index;

// Whether the rows reach within a row spacing of the pole beyond `edge_lat` (a global grid's polar
// cap, which LatLonGrid::sample fills toward the pole) — the same 1 % slack as the sampling.
bool reaches_pole(double gap_to_pole, double dlat) { return gap_to_pole <= 1.01 * dlat; }

[[noreturn]] void bad(const std::string& field, const std::string& what) {
  throw InputError("mask." + field + ": " + what + " (the file's metadata is damaged or was not written by lodglobe build)");
}

// A non-negative integer (JSON from a file holds one as unsigned, built in code as signed).
bool count_of(const nlohmann::json& v, uint64_t& out) {
  if (v.is_number_unsigned()) return out = v.get<uint64_t>(), true;
  if (v.is_number_integer() && v.get<int64_t>() >= 0) return out = uint64_t(v.get<int64_t>()), true;
  return false;
}

double number(const nlohmann::json& j, const char* field) {
  if (!j.contains(field) || !j[field].is_number()) bad(field, "missing or not a number");
  const double x = j[field].get<double>();
  if (!std::isfinite(x)) bad(field, "not finite");
  return x;
}

}  // namespace

bool ValidityMask::covers_sphere(const LatLonGrid& grid) {
  const size_t nr = grid.rows();
  if (nr < 2 || !grid.global_lon) return false;
  return reaches_pole(grid.lat.front() + 90.0, grid.lat[1] - grid.lat[0]) &&
         reaches_pole(90.0 - grid.lat.back(), grid.lat[nr - 1] - grid.lat[nr - 2]);
}

bool ValidityMask::covers_sphere() const {
  return wrap_lon && reaches_pole(lat0 + 90.0, dlat) && reaches_pole(90.0 - (lat0 + double(rows - 1) * dlat), dlat);
}

bool ValidityMask::needed_for(const LatLonGrid& grid) { return !grid.missing.empty() || !covers_sphere(grid); }

std::optional<ValidityMask> ValidityMask::from_grid(const LatLonGrid& grid) {
  const size_t nr = grid.rows(), nc = grid.cols();
  if (!needed_for(grid)) return std::nullopt;
  if ((!grid.missing.empty() && grid.missing.size() != nr * nc) || nr < 2 || nc < 2 || nr > kMaxSide || nc > kMaxSide)
    return std::nullopt;
  ValidityMask m;
  m.rows = uint32_t(nr);
  m.cols = uint32_t(nc);
  m.lat0 = grid.lat.front();
  m.dlat = (grid.lat.back() - grid.lat.front()) / double(nr - 1);
  m.lon0 = grid.lon.front();
  m.wrap_lon = grid.global_lon;
  // A wrapping grid's columns are a whole turn: the step that closes the circle exactly (the view's
  // texture repeats with it).
  m.dlon = m.wrap_lon ? 360.0 / double(nc) : (grid.lon.back() - grid.lon.front()) / double(nc - 1);
  if (!(m.dlat > 0) || !(m.dlon > 0)) return std::nullopt;
  // Evenly spaced axes map onto themselves; an uneven one takes, for each uniform row or column, the
  // nearest of the grid's own.
  std::vector<size_t> src_row(nr), src_col(nc);
  for (size_t r = 0; r < nr; ++r) src_row[r] = nearest_index(grid.lat, m.lat0 + double(r) * m.dlat);
  for (size_t c = 0; c < nc; ++c) src_col[c] = nearest_index(grid.lon, m.lon0 + double(c) * m.dlon);
  m.valid.resize(nr * nc);
  for (size_t r = 0; r < nr; ++r)
    for (size_t c = 0; c < nc; ++c)
      m.valid[r * nc + c] = !grid.missing.empty() && grid.missing[src_row[r] * nc + src_col[c]] ? 0 : 1;
  if (m.runs().size() > kMaxRuns) return std::nullopt;
  return m;
}

size_t ValidityMask::missing_cells() const { return size_t(std::count(valid.begin(), valid.end(), uint8_t(0))); }

std::vector<uint64_t> ValidityMask::runs() const {
  std::vector<uint64_t> out;
  uint8_t current = 1;  // the first run counts valid cells
  uint64_t length = 0;
  for (uint8_t v : valid) {
    if (v != current) {
      out.push_back(length);
      current = v;
      length = 0;
    }
    ++length;
  }
  out.push_back(length);
  return out;
}

nlohmann::json ValidityMask::to_json() const {
  nlohmann::json j = {{"rows", rows}, {"cols", cols},         {"lat0", lat0},
                      {"dlat", dlat}, {"lon0", lon0},         {"dlon", dlon},
                      {"wrap_lon", wrap_lon}, {"missing_cells", missing_cells()}, {"runs", runs()}};
  if (plane) j["plane"] = {{"lon0", plane->lon0}, {"lon1", plane->lon1}, {"lat0", plane->lat0}, {"lat1", plane->lat1}};
  return j;
}

ValidityMask ValidityMask::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw InputError("mask: not a JSON object (the file's metadata is damaged)");
  ValidityMask m;
  uint64_t side[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    const char* name = i == 0 ? "rows" : "cols";
    if (!j.contains(name) || !count_of(j[name], side[i]) || side[i] < 2 || side[i] > kMaxSide)
      bad(name, "must be an integer 2.." + std::to_string(kMaxSide));
  }
  m.rows = uint32_t(side[0]);
  m.cols = uint32_t(side[1]);
  m.lat0 = number(j, "lat0");
  m.dlat = number(j, "dlat");
  m.lon0 = number(j, "lon0");
  m.dlon = number(j, "dlon");
  if (!(m.dlat > 0) || !(m.dlon > 0)) bad(m.dlat > 0 ? "dlon" : "dlat", "the spacing must be positive");
  if (m.lat0 < -90.0 - m.dlat || m.lat0 + (m.rows - 1) * m.dlat > 90.0 + m.dlat)
    bad("lat0", "the rows lie outside -90..90 degrees");
  if (!j.contains("wrap_lon") || !j["wrap_lon"].is_boolean()) bad("wrap_lon", "missing or not true/false");
  m.wrap_lon = j["wrap_lon"].get<bool>();
  if (m.wrap_lon && std::abs(m.cols * m.dlon - 360.0) > 1e-6) bad("dlon", "a wrapping mask's columns must cover 360 degrees");
  if (!m.wrap_lon && (m.cols - 1) * m.dlon >= 360.0) bad("dlon", "the columns span more than a turn");
  if (!j.contains("runs") || !j["runs"].is_array()) bad("runs", "missing or not an array");
  const auto& runs = j["runs"];
  const uint64_t cells = uint64_t(m.rows) * m.cols;
  if (runs.empty() || runs.size() > kMaxRuns + 1) bad("runs", "must hold 1.." + std::to_string(kMaxRuns + 1) + " run lengths");
  // The lengths are checked (and summed) before anything is allocated.
  uint64_t covered = 0;
  for (size_t i = 0; i < runs.size(); ++i) {
    uint64_t length = 0;
    if (!count_of(runs[i], length)) bad("runs", "entry " + std::to_string(i) + " is not a non-negative integer");
    if (length == 0 && i > 0) bad("runs", "entry " + std::to_string(i) + " is 0 (only the first run may be empty)");
    if (length > cells - covered) bad("runs", "the runs cover more than rows x cols = " + std::to_string(cells) + " cells");
    covered += length;
  }
  if (covered != cells) bad("runs", "the runs cover " + std::to_string(covered) + " cells, rows x cols = " + std::to_string(cells));
  m.valid.reserve(size_t(cells));
  uint8_t value = 1;
  for (const auto& run : runs) {
    uint64_t length = 0;
    count_of(run, length);
    m.valid.insert(m.valid.end(), size_t(length), value);
    value ^= 1;
  }
  if (j.contains("plane")) {
    const auto& w = j["plane"];
    if (!w.is_object()) bad("plane", "not an object {lon0, lon1, lat0, lat1}");
    PlaneWindow pw;
    for (auto [name, field] : {std::pair{"lon0", &pw.lon0}, {"lon1", &pw.lon1}, {"lat0", &pw.lat0}, {"lat1", &pw.lat1}}) {
      if (!w.contains(name) || !w[name].is_number() || !std::isfinite(w[name].get<double>()))
        bad(std::string("plane.") + name, "missing or not a finite number");
      *field = w[name].get<double>();
    }
    if (!(pw.lon1 > pw.lon0) || !(pw.lat1 > pw.lat0)) bad("plane", "the window must have lon1 > lon0 and lat1 > lat0");
    m.plane = pw;
  }
  uint64_t stated = 0;
  if (j.contains("missing_cells") && (!count_of(j["missing_cells"], stated) || stated != m.missing_cells()))
    bad("missing_cells", "does not match the runs (" + std::to_string(m.missing_cells()) + " missing)");
  return m;
}

double ValidityMask::coverage(double lat_deg, double lon_deg) const {
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg) || valid.size() != size_t(rows) * cols) return 0.0;
  const double last = double(rows - 1);
  double fr = (lat_deg - lat0) / dlat;
  if (fr < 0) {
    if (!reaches_pole(lat0 + 90.0, dlat) && fr < -0.5) return 0.0;
    fr = 0;
  } else if (fr > last) {
    if (!reaches_pole(90.0 - (lat0 + last * dlat), dlat) && fr > last + 0.5) return 0.0;
    fr = last;
  }
  double rel = std::fmod(lon_deg - lon0, 360.0);
  if (rel < 0) rel += 360.0;
  size_t c0 = 0, c1 = 0;
  double t = 0;
  if (wrap_lon) {
    const double fc = rel / dlon;
    const double fl = std::floor(fc);
    t = fc - fl;
    c0 = size_t(fl) % cols;
    c1 = (c0 + 1) % cols;
  } else {
    const double span = double(cols - 1) * dlon;
    double fc;
    if (rel <= span) fc = rel / dlon;
    else if (rel <= span + 0.5 * dlon) fc = double(cols - 1);  // within half a cell east of the last column
    else if (rel >= 360.0 - 0.5 * dlon) fc = 0;                  // within half a cell west of the first
    else return 0.0;
    const double fl = std::min(std::floor(fc), double(cols - 1));
    c0 = size_t(fl);
    c1 = std::min<size_t>(c0 + 1, cols - 1);
    t = fc - fl;
  }
  const size_t r0 = std::min<size_t>(size_t(fr), rows - 1), r1 = std::min<size_t>(r0 + 1, rows - 1);
  const double s = fr - double(r0);
  auto at = [&](size_t r, size_t c) { return double(valid[r * cols + c]); };
  return (1 - s) * ((1 - t) * at(r0, c0) + t * at(r0, c1)) + s * ((1 - t) * at(r1, c0) + t * at(r1, c1));
}

bool ValidityMask::valid_at(double lat_deg, double lon_deg) const { return coverage(lat_deg, lon_deg) >= 0.5; }

bool ValidityMask::valid_at_point(const Vec3& p) const {
  if (plane) return valid_at(plane->lat0 + p[1] * (plane->lat1 - plane->lat0), plane->lon0 + p[0] * (plane->lon1 - plane->lon0));
  const LatLon g = lat_lon_degrees(p);
  return valid_at(g.lat, g.lon);
}

std::vector<uint8_t> no_data_flags(const ScalarMesh& mesh, const ValidityMask& mask) {
  std::vector<uint8_t> out;
  if (!mask.applies_to(mesh.domain)) return out;
  out.resize(mesh.vertex_count());
  for (size_t i = 0; i < out.size(); ++i) out[i] = mask.valid_at_point(mesh.positions[i]) ? 0 : 1;
  return out;
}

std::vector<uint8_t> vertex_has_data(const ScalarMesh& mesh, const ValidityMask& mask) {
  std::vector<uint8_t> out(mesh.vertex_count());
  for (size_t i = 0; i < out.size(); ++i) out[i] = mask.valid_at_point(mesh.positions[i]) ? 1 : 0;
  const std::vector<uint8_t> at = out;
  for (const Triangle& t : mesh.triangles)
    if (at[t[0]] || at[t[1]] || at[t[2]]) out[t[0]] = out[t[1]] = out[t[2]] = 1;
  return out;
}

}  // namespace lodglobe
