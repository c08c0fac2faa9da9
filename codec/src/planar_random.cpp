// Random planar test sets: seeded points in the unit square, Delaunay-triangulated with CGAL.
#include "lodglobe/planar.hpp"

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace lodglobe {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<uint32_t, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using Point = Kernel::Point_2;

// 53 random bits scaled to [0, 1): exact in a double and identical on every standard library,
// unlike std::uniform_real_distribution whose algorithm is unspecified.
double unit_uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t");
  const size_t e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

}  // namespace

ScalarMesh make_planar_random(size_t n, uint64_t seed) {
  if (n < 4 || n > kMaxPlanarPoints)
    throw InputError("planar point count " + std::to_string(n) + " is out of range; use 4.." +
                     std::to_string(kMaxPlanarPoints) + " (the 4 square corners are always included)");
  std::mt19937_64 rng(seed);
  std::vector<std::pair<Point, uint32_t>> pts;
  pts.reserve(n);
  pts.push_back({Point(0, 0), 0});
  pts.push_back({Point(1, 0), 1});
  pts.push_back({Point(1, 1), 2});
  pts.push_back({Point(0, 1), 3});
  for (size_t i = 4; i < n; ++i) {
    const double x = unit_uniform(rng);
    const double y = unit_uniform(rng);
    pts.push_back({Point(x, y), static_cast<uint32_t>(i)});
  }

  Delaunay dt;
  dt.insert(pts.begin(), pts.end());  // spatially sorted insertion, deterministic for a given input
  if (dt.number_of_vertices() < n) {
    // Two draws coincided (odds ~ n^2 / 2^107): the triangulation kept one of them. Redraw the lost
    // ones from the continuing stream so every index still gets its own vertex.
    std::vector<uint8_t> present(n, 0);
    for (auto v = dt.finite_vertices_begin(); v != dt.finite_vertices_end(); ++v) present[v->info()] = 1;
    for (size_t i = 0; i < n; ++i) {
      while (!present[i]) {
        const Point p(unit_uniform(rng), unit_uniform(rng));
        const size_t before = dt.number_of_vertices();
        const Delaunay::Vertex_handle v = dt.insert(p);
        if (dt.number_of_vertices() > before) {
          v->info() = static_cast<uint32_t>(i);
          pts[i].first = p;
          present[i] = 1;
        }
      }
    }
  }

  ScalarMesh m;
  m.domain = Domain::plane;
  m.radius = 1.0;
  m.positions.resize(n);
  for (size_t i = 0; i < n; ++i) m.positions[i] = {pts[i].first.x(), pts[i].first.y(), 0.0};
  m.values.assign(n, 0.0);
  m.triangles.reserve(dt.number_of_faces());
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    Triangle t = {f->vertex(0)->info(), f->vertex(1)->info(), f->vertex(2)->info()};  // CGAL faces are CCW
    // Canonical form (smallest id first, cyclic order kept), then sorted: independent of CGAL's storage.
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    m.triangles.push_back(t);
  }
  std::sort(m.triangles.begin(), m.triangles.end());
  return m;
}

std::vector<double> sample_window(const LatLonGrid& grid, const std::vector<Vec3>& xy_positions, const PlanarWindow& w) {
  std::vector<double> out(xy_positions.size());
  for (size_t i = 0; i < xy_positions.size(); ++i) {
    const double lon = w.lon0 + xy_positions[i][0] * (w.lon1 - w.lon0);
    const double lat = w.lat0 + xy_positions[i][1] * (w.lat1 - w.lat0);
    out[i] = grid.sample(lat, lon);
  }
  return out;
}

PlanarWindow parse_window(const std::string& text) {
  const std::string form = "; expected LON0,LON1,LAT0,LAT1 in degrees, e.g. -30,60,-20,50";
  std::vector<double> v;
  for (size_t b = 0;;) {
    const size_t e = text.find(',', b);
    const std::string tok = trim(text.substr(b, e == std::string::npos ? std::string::npos : e - b));
    double x = 0;
    const auto [p, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), x);
    if (tok.empty() || ec != std::errc() || p != tok.data() + tok.size() || !std::isfinite(x))
      throw InputError("window '" + text + "': '" + tok + "' is not a finite number" + form);
    v.push_back(x);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  if (v.size() != 4)
    throw InputError("window '" + text + "' has " + std::to_string(v.size()) + " numbers, not 4" + form);
  const PlanarWindow w{v[0], v[1], v[2], v[3]};
  if (!(w.lon0 < w.lon1) || w.lon1 - w.lon0 > 360.0)
    throw InputError("window '" + text + "': need LON0 < LON1 <= LON0 + 360" + form);
  if (!(w.lat0 < w.lat1) || w.lat0 < -90.0 || w.lat1 > 90.0)
    throw InputError("window '" + text + "': need -90 <= LAT0 < LAT1 <= 90" + form);
  return w;
}

}  // namespace lodglobe
