#include "lodglobe/position_grid.hpp"

#include <algorithm>

namespace lodglobe {

PositionGrid PositionGrid::for_sphere(int bits) {
  PositionGrid g;
  g.bits = bits;
  g.origin = {-1.0f, -1.0f, -1.0f};
  g.range = 2.0f;
  return g;
}

PositionGrid PositionGrid::for_positions(std::span<const Vec3> positions, int bits) {
  PositionGrid g;
  g.bits = bits;
  if (positions.empty()) return g;
  Vec3 lo = positions[0], hi = positions[0];
  for (const Vec3& p : positions)
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], p[c]), hi[c] = std::max(hi[c], p[c]);
  double extent = 0;
  for (int c = 0; c < 3; ++c) extent = std::max(extent, hi[c] - lo[c]);
  if (!(extent > 0)) extent = 1;
  // Float origin at or below the minimum, and a range a little wider than the extent so that the
  // float rounding of origin and range never pushes a point past the last grid line.
  for (int c = 0; c < 3; ++c) {
    float o = float(lo[c]);
    while (double(o) > lo[c]) o = std::nextafter(o, -std::numeric_limits<float>::infinity());
    g.origin[c] = o;
  }
  g.range = float(extent * (1 + 1e-6)) + std::numeric_limits<float>::min();
  return g;
}

void snap_positions(std::vector<Vec3>& positions, const PositionGrid& grid) {
  for (Vec3& p : positions) p = grid.snap(p);
}

}  // namespace lodglobe
