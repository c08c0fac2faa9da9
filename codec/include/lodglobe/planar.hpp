// Generated planar test sets: random points in the unit square, Delaunay-triangulated, optionally
// carrying a window of a lat/lon grid mapped onto the square.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "lodglobe/grid.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe {

inline constexpr size_t kMaxPlanarPoints = 50'000'000;

// The geographic window that the unit square stands for: x = 0..1 -> lon0..lon1, y = 0..1 -> lat0..lat1.
struct PlanarWindow {
  double lon0 = -180, lon1 = 180, lat0 = -90, lat1 = 90;
};

// n points: the corners (0,0), (1,0), (1,1), (0,1) first, then n-4 uniform points drawn from
// std::mt19937_64(seed) (53 random bits per coordinate, so the sequence is the same with every
// standard library), Delaunay-triangulated (CGAL). Vertex i is the i-th point generated; triangles are
// counter-clockwise seen from +z and sorted, so the mesh is a pure function of (n, seed). Domain plane,
// z = 0, radius 1, values 0. Throws InputError unless 4 <= n <= kMaxPlanarPoints.
ScalarMesh make_planar_random(size_t n, uint64_t seed);

// Samples the grid at plane positions, mapping x linearly to longitude and y to latitude.
std::vector<double> sample_window(const LatLonGrid& grid, const std::vector<Vec3>& xy_positions, const PlanarWindow& window);

// Parses "LON0,LON1,LAT0,LAT1" (degrees). Requires finite numbers, lon0 < lon1 <= lon0 + 360 and
// -90 <= lat0 < lat1 <= 90; throws InputError otherwise.
PlanarWindow parse_window(const std::string& text);

}  // namespace lodglobe
