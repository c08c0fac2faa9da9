// Icosphere generation. The edge -> midpoint lookup uses a compressed adjacency (CSR) keyed by the
// lower vertex id of each edge instead of a node-based map: at level 10 the map would hold ~16M
// heap nodes, whereas the CSR costs 16 bytes per edge and a scan of at most 6 neighbours.
#include "lodglobe/icosphere.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace lodglobe {
namespace {

constexpr uint32_t kUnset = std::numeric_limits<uint32_t>::max();

Vec3 normalized(const Vec3& p) {
  const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
  return {p[0] / n, p[1] / n, p[2] / n};
}

void check_level(int level) {
  if (level < 0 || level > kMaxIcosphereLevel) {
    throw InputError("icosphere level " + std::to_string(level) + " is out of range; use 0.." +
                     std::to_string(kMaxIcosphereLevel) + " (level L has 10*4^L+2 vertices)");
  }
}

// One 4-to-1 split: appends the midpoints to `positions` and returns the new triangle list.
std::vector<Triangle> split(std::vector<Vec3>& positions, const std::vector<Triangle>& tris) {
  const size_t nv = positions.size();
  // Every undirected edge of a closed, consistently oriented mesh appears exactly once as a directed
  // half-edge a->b with a < b, so counting those gives each vertex's list of higher neighbours.
  std::vector<uint32_t> start(nv + 1, 0);
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i)
      if (t[i] < t[(i + 1) % 3]) ++start[t[i] + 1];
  for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  const size_t ne = start[nv];
  std::vector<uint32_t> nbr(ne), mid(ne, kUnset);
  {
    std::vector<uint32_t> cursor(start.begin(), start.end() - 1);
    for (const Triangle& t : tris)
      for (int i = 0; i < 3; ++i)
        if (t[i] < t[(i + 1) % 3]) nbr[cursor[t[i]]++] = t[(i + 1) % 3];
  }

  // Midpoints are created in face order, edges ab, bc, ca: this fixes the vertex numbering.
  auto midpoint = [&](uint32_t a, uint32_t b) -> uint32_t {
    const uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
    for (uint32_t k = start[lo]; k < start[lo + 1]; ++k) {
      if (nbr[k] != hi) continue;
      if (mid[k] == kUnset) {
        mid[k] = static_cast<uint32_t>(positions.size());
        const Vec3& p = positions[a];
        const Vec3& q = positions[b];
        positions.push_back(normalized({p[0] + q[0], p[1] + q[1], p[2] + q[2]}));
      }
      return mid[k];
    }
    throw std::logic_error("icosphere: edge missing from adjacency (mesh not closed)");
  };

  std::vector<Triangle> out;
  out.reserve(tris.size() * 4);
  for (const Triangle& t : tris) {
    const uint32_t ab = midpoint(t[0], t[1]);
    const uint32_t bc = midpoint(t[1], t[2]);
    const uint32_t ca = midpoint(t[2], t[0]);
    // The three corner triangles and the centre one all keep the parent's orientation.
    out.push_back({t[0], ab, ca});
    out.push_back({ab, t[1], bc});
    out.push_back({ca, bc, t[2]});
    out.push_back({ab, bc, ca});
  }
  return out;
}

}  // namespace

size_t icosphere_vertex_count(int level) {
  check_level(level);
  return 10 * (size_t{1} << (2 * level)) + 2;
}

ScalarMesh make_icosphere(int level) {
  check_level(level);
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  ScalarMesh m;
  m.domain = Domain::sphere;
  m.radius = kEarthRadius;
  m.positions.reserve(icosphere_vertex_count(level));
  const Vec3 ico[12] = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                        {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                        {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (const Vec3& p : ico) m.positions.push_back(normalized(p));
  // Counter-clockwise seen from outside: five around vertex 0, five adjacent, five around 3, five adjacent.
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int l = 0; l < level; ++l) m.triangles = split(m.positions, m.triangles);
  m.values.assign(m.positions.size(), 0.0);
  return m;
}

}  // namespace lodglobe
