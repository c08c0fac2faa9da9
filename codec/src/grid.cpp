// What every lat/lon grid reader shares (grid_netcdf.cpp, grid_gtx.cpp): the grid spec, the one
// normalised layout (latitude ascending, longitude ascending from [0, 360)), the missing-cell policy
// and its fill, and the bilinear sampling of the result, so sampling has a single code path
// whatever the file format.
#include "lodglobe/grid.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "grid_layout.hpp"

namespace lodglobe {
namespace grid_detail {

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

size_t nearest_index(const std::vector<double>& axis, double x) {
  const auto it = std::lower_bound(axis.begin(), axis.end(), x);
  if (it == axis.begin()) return 0;
  if (it == axis.end()) return axis.size() - 1;
  const size_t i = size_t(it - axis.begin());
  return (x - axis[i - 1] <= axis[i] - x) ? i - 1 : i;
}

double mod360(double a) {
  double d = std::fmod(a, 360.0);
  if (d < 0) d += 360.0;
  if (d >= 360.0) d -= 360.0;  // -tiny + 360 can round up to exactly 360
  return d;
}

// Returns the source order (ascending) or throws when the values are not strictly monotonic.
std::vector<size_t> ascending_order(const std::vector<double>& v, const std::string& where) {
  std::vector<size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), size_t{0});
  if (v.size() >= 2 && v[1] < v[0]) std::reverse(idx.begin(), idx.end());
  for (size_t j = 1; j < idx.size(); ++j)
    if (!(v[idx[j]] > v[idx[j - 1]]))
      throw InputError(where + " is not strictly monotonic (values " + fmt(v[idx[j - 1]]) + " and " + fmt(v[idx[j]]) +
                       "); lodglobe needs a regular lat/lon grid");
  return idx;
}

LonLayout arrange_lon(const std::vector<double>& raw, const std::string& where) {
  if (raw.size() < 2) throw InputError(where + " has " + std::to_string(raw.size()) + " value(s); at least 2 are needed");
  const std::vector<size_t> idx = ascending_order(raw, where);
  std::vector<double> v(idx.size());
  for (size_t j = 0; j < idx.size(); ++j) v[j] = raw[idx[j]];
  size_t n = v.size();
  // A last column repeating the first one a full turn later (etopo20: 20.17 .. 380.17) is redundant.
  if (n >= 3) {
    const double sp = (v[n - 1] - v[0]) / static_cast<double>(n - 1);
    if (std::abs(v[n - 1] - v[0] - 360.0) <= 0.1 * sp) --n;
  }
  const double span = v[n - 1] - v[0];
  if (span >= 360.0)
    throw InputError(where + " spans " + fmt(span) + " degrees, more than a full circle; lodglobe needs each longitude once");
  const double sp = span / static_cast<double>(n - 1);
  LonLayout out;
  out.global = std::abs(sp * static_cast<double>(n) - 360.0) <= sp / 2;
  out.lon.resize(n);
  out.src.resize(n);
  if (out.global) {
    // Rotate so the columns start at the smallest longitude in [0, 360): -180..180 becomes 0..360.
    std::vector<double> m(n);
    for (size_t j = 0; j < n; ++j) m[j] = mod360(v[j]);
    const size_t k = static_cast<size_t>(std::min_element(m.begin(), m.end()) - m.begin());
    for (size_t j = 0; j < n; ++j) {
      out.lon[j] = m[(k + j) % n];
      out.src[j] = idx[(k + j) % n];
    }
    for (size_t j = 1; j < n; ++j)
      if (!(out.lon[j] > out.lon[j - 1]))
        throw InputError(where + " has two columns at the same longitude (" + fmt(out.lon[j]) + " after wrapping to [0, 360))");
  } else {
    // A regional grid keeps its contiguous order, shifted by whole turns so it starts in [0, 360).
    const double shift = 360.0 * std::floor(v[0] / 360.0);
    for (size_t j = 0; j < n; ++j) {
      out.lon[j] = v[j] - shift;
      out.src[j] = idx[j];
    }
    // A start within rounding of a whole turn can miss [0, 360) (found by fuzz_grid_gtx: -1e-229
    // + 360 rounds to 360, and -2e-323 / 360 to -0, so nothing is shifted): it starts at 0 then.
    if (!(out.lon[0] >= 0.0 && out.lon[0] < 360.0)) {
      const double start = mod360(v[0]);
      for (size_t j = 0; j < n; ++j) out.lon[j] = start + (v[j] - v[0]);
    }
  }
  return out;
}

// Fills NaN cells ring by ring from their valid 4-neighbours (Jacobi style: a ring only sees values
// of earlier rings, so the result does not depend on any traversal order). Returns the count filled.
size_t fill_missing(std::vector<float>& d, size_t rows, size_t cols, bool wrap) {
  enum : uint8_t { kValid = 0, kMissing = 1, kQueued = 2 };
  const size_t n = d.size();
  std::vector<uint8_t> state(n, kValid);
  size_t missing = 0;
  for (size_t i = 0; i < n; ++i)
    if (std::isnan(d[i])) state[i] = kMissing, ++missing;
  if (missing == 0) return 0;

  auto for_neighbours = [&](size_t i, auto&& fn) {
    const size_t r = i / cols, c = i % cols;
    if (r > 0) fn(i - cols);
    if (r + 1 < rows) fn(i + cols);
    if (c > 0) fn(i - 1);
    else if (wrap && cols > 1) fn(i + cols - 1);
    if (c + 1 < cols) fn(i + 1);
    else if (wrap && cols > 1) fn(i + 1 - cols);
  };

  std::vector<size_t> front, next;
  for (size_t i = 0; i < n; ++i) {
    if (state[i] != kMissing) continue;
    bool touches = false;
    for_neighbours(i, [&](size_t j) { touches |= state[j] == kValid; });
    if (touches) front.push_back(i);
  }
  for (size_t i : front) state[i] = kQueued;
  std::vector<float> value;
  while (!front.empty()) {
    value.resize(front.size());
    for (size_t k = 0; k < front.size(); ++k) {
      double sum = 0;
      int count = 0;
      for_neighbours(front[k], [&](size_t j) {
        if (state[j] == kValid) sum += d[j], ++count;
      });
      value[k] = static_cast<float>(sum / count);  // count >= 1: queued next to a filled cell
    }
    for (size_t k = 0; k < front.size(); ++k) d[front[k]] = value[k], state[front[k]] = kValid;
    next.clear();
    for (size_t i : front)
      for_neighbours(i, [&](size_t j) {
        if (state[j] == kMissing) state[j] = kQueued, next.push_back(j);
      });
    std::swap(front, next);
  }
  return missing;
}

void finish_grid(LatLonGrid& g, size_t missing, const MissingPolicy& policy, const std::string& where,
                 const std::string& all_missing_hint) {
  const size_t total = g.data.size();
  const double frac = static_cast<double>(missing) / static_cast<double>(total);
  if (missing == total)
    throw InputError(where + ": all " + std::to_string(total) + " cells of the slice are missing (fill value, valid range or NaN)" +
                     all_missing_hint);
  if (frac > policy.max_missing_fraction) {
    char pct[64];
    std::snprintf(pct, sizeof pct, "%.1f%% of the %zu cells", 100.0 * frac, total);
    throw InputError(where + ": " + pct + " are missing (fill value, valid range or NaN), more than the allowed " +
                     fmt(100.0 * policy.max_missing_fraction) + "%; choose another variable or index, or raise the limit");
  }
  if (missing > 0) {
    g.missing.resize(g.data.size());
    for (size_t i = 0; i < g.data.size(); ++i) g.missing[i] = std::isnan(g.data[i]) ? 1 : 0;
  }
  g.filled_missing = fill_missing(g.data, g.rows(), g.cols(), g.global_lon);
  g.update_stats();
}

}  // namespace grid_detail

namespace {

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

}  // namespace

using grid_detail::mod360;

GridSpec parse_grid_spec(const std::string& spec) {
  const std::string form = "; expected FILE[:VAR[:I[,J...]]], e.g. data.nc:SST:0";
  if (spec.empty()) throw InputError("empty grid spec" + form);
  std::vector<std::string> parts;
  for (size_t b = 0;;) {
    const size_t e = spec.find(':', b);
    parts.push_back(spec.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  // Prefer the longest prefix that names an existing file, so paths containing ':' still work.
  size_t take = 1;
  for (size_t k = parts.size(); k >= 2; --k) {
    std::error_code ec;
    const std::string prefix = join(std::vector<std::string>(parts.begin(), parts.begin() + static_cast<long>(k)), ":");
    if (std::filesystem::is_regular_file(prefix, ec)) {
      take = k;
      break;
    }
  }
  GridSpec g;
  g.path = join(std::vector<std::string>(parts.begin(), parts.begin() + static_cast<long>(take)), ":");
  if (g.path.empty()) throw InputError("grid spec '" + spec + "' has no file name" + form);
  const size_t rest = parts.size() - take;
  if (rest > 2) throw InputError("grid spec '" + spec + "' has too many ':' fields" + form);
  if (rest >= 1) g.variable = parts[take];
  if (rest == 2 && !parts[take + 1].empty()) {
    const std::string& list = parts[take + 1];
    for (size_t b = 0;;) {
      const size_t e = list.find(',', b);
      const std::string tok = list.substr(b, e == std::string::npos ? std::string::npos : e - b);
      long v = -1;
      const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
      if (tok.empty() || ec != std::errc() || p != tok.data() + tok.size() || v < 0)
        throw InputError("grid spec '" + spec + "': index '" + tok + "' is not a non-negative integer" + form);
      g.index.push_back(v);
      if (e == std::string::npos) break;
      b = e + 1;
    }
  }
  return g;
}

void LatLonGrid::update_stats() {
  if (data.empty()) return;
  const auto [lo, hi] = std::minmax_element(data.begin(), data.end());
  min_value = *lo;
  max_value = *hi;
  const size_t c = cols();
  if (c == 0 || data.size() < c) return;
  south_pole_value = std::accumulate(data.begin(), data.begin() + static_cast<long>(c), 0.0) / static_cast<double>(c);
  north_pole_value = std::accumulate(data.end() - static_cast<long>(c), data.end(), 0.0) / static_cast<double>(c);
}

namespace {

// Index c with v[c] <= x < v[c+1] (c = n-2 when x == v[n-1]); x must lie in [v[0], v[n-1]].
// A guess from the mean spacing plus a short walk makes this O(1) on the usual regular grids.
size_t locate(const std::vector<double>& v, double x) {
  const size_t n = v.size();
  const double guess = (x - v[0]) / (v[n - 1] - v[0]) * static_cast<double>(n - 1);
  size_t c = guess <= 0 ? 0 : std::min(static_cast<size_t>(guess), n - 2);
  while (c > 0 && x < v[c]) --c;
  while (c + 2 < n && x >= v[c + 1]) ++c;
  return c;
}

struct Weights {
  size_t c0 = 0, c1 = 0;
  double t = 0;
};

Weights lon_weights(const LatLonGrid& g, double lon_deg) {
  const std::vector<double>& lon = g.lon;
  const size_t n = lon.size();
  if (n < 2) return {};
  const double x = lon[0] + mod360(lon_deg - lon[0]);  // in [lon[0], lon[0] + 360)
  if (x >= lon[n - 1]) {
    if (g.global_lon) return {n - 1, 0, (x - lon[n - 1]) / (lon[0] + 360.0 - lon[n - 1])};
    // Outside a regional grid: clamp to the edge that is nearer around the circle.
    return x - lon[n - 1] <= lon[0] + 360.0 - x ? Weights{n - 1, n - 1, 0} : Weights{0, 0, 0};
  }
  const size_t c = locate(lon, x);
  return {c, c + 1, (x - lon[c]) / (lon[c + 1] - lon[c])};
}

}  // namespace

double LatLonGrid::sample(double lat_deg, double lon_deg) const {
  const size_t nr = rows(), nc = cols();
  if (nr == 0 || nc == 0 || data.size() != nr * nc) return std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg)) return std::numeric_limits<double>::quiet_NaN();
  const double south = std::isnan(south_pole_value)
                           ? std::accumulate(data.begin(), data.begin() + static_cast<long>(nc), 0.0) / static_cast<double>(nc)
                           : south_pole_value;
  const double north = std::isnan(north_pole_value)
                           ? std::accumulate(data.end() - static_cast<long>(nc), data.end(), 0.0) / static_cast<double>(nc)
                           : north_pole_value;
  constexpr double kPoleEps = 1e-9;
  const bool south_row_on_pole = lat.front() <= -90.0 + kPoleEps;
  const bool north_row_on_pole = lat.back() >= 90.0 - kPoleEps;
  const Weights w = lon_weights(*this, lon_deg);
  // A row lying on a pole is one point: its mean stands for all its cells.
  auto row = [&](size_t r) -> double {
    if (r == 0 && south_row_on_pole) return south;
    if (r == nr - 1 && north_row_on_pole) return north;
    return (1.0 - w.t) * at(r, w.c0) + w.t * at(r, w.c1);
  };
  const double la = std::clamp(lat_deg, -90.0, 90.0);
  if (nr == 1) return row(0);
  if (la <= lat.front()) {
    const double gap = lat.front() + 90.0;
    if (south_row_on_pole || gap > 1.01 * (lat[1] - lat[0])) return row(0);  // at the pole row, or regional: clamp
    const double t = (la + 90.0) / gap;
    return (1.0 - t) * south + t * row(0);
  }
  if (la >= lat.back()) {
    const double gap = 90.0 - lat.back();
    if (north_row_on_pole || gap > 1.01 * (lat[nr - 1] - lat[nr - 2])) return row(nr - 1);
    const double t = (90.0 - la) / gap;
    return (1.0 - t) * north + t * row(nr - 1);
  }
  const size_t r = locate(lat, la);
  const double t = (la - lat[r]) / (lat[r + 1] - lat[r]);
  return (1.0 - t) * row(r) + t * row(r + 1);
}

double LatLonGrid::sample_nearest(double lat_deg, double lon_deg) const {
  const size_t nr = rows(), nc = cols();
  if (nr == 0 || nc == 0 || data.size() != nr * nc) return std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(lat_deg) || !std::isfinite(lon_deg)) return std::numeric_limits<double>::quiet_NaN();
  const auto nearest = grid_detail::nearest_index;
  const size_t row = nearest(lat, lat_deg);
  double x = lon_deg;
  if (global_lon) {
    x = std::fmod(x - lon.front(), 360.0);
    if (x < 0) x += 360.0;
    x += lon.front();
    // Past the last column the nearest may be the first one, across the wrap.
    const size_t c = nearest(lon, x);
    const double to_first = lon.front() + 360.0 - x;
    if (c == nc - 1 && x > lon.back() && to_first < x - lon.back()) return at(row, 0);
    return at(row, c);
  }
  return at(row, nearest(lon, x));
}

std::vector<double> sample_grid(const LatLonGrid& grid, const std::vector<Vec3>& unit_positions, bool nearest) {
  std::vector<double> out(unit_positions.size());
  for (size_t i = 0; i < unit_positions.size(); ++i) {
    const LatLon g = lat_lon_degrees(unit_positions[i]);
    out[i] = nearest ? grid.sample_nearest(g.lat, g.lon) : grid.sample(g.lat, g.lon);
  }
  return out;
}

}  // namespace lodglobe
