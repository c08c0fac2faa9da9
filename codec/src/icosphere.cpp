// Icosphere generation. The edge -> midpoint lookup uses a compressed adjacency (CSR) keyed by the
// lower vertex id of each edge instead of a node-based map: at level 10 the map would hold ~16M
// heap nodes, whereas the CSR costs 8 bytes per edge and a scan of at most 6 neighbours. Triangles
// are subdivided in place in a buffer reserved at its final size.
#include "lodglobe/icosphere.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "lodglobe/huge_pages.hpp"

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

// Scratch arrays reused across levels so that each level does not fault in fresh pages.
struct Workspace {
  std::vector<uint32_t> start, cursor, nbr, mid;
};

// The midpoint id of edge (a, b) in the edge table (kUnset until assigned).
uint32_t& midpoint_slot(Workspace& w, uint32_t a, uint32_t b) {
  const uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
  for (uint32_t k = w.start[lo]; k < w.start[lo + 1]; ++k)
    if (w.nbr[k] == hi) return w.mid[k];
  throw std::logic_error("icosphere: edge missing from adjacency (mesh not closed)");
}

// The edge table of `tris` (every undirected edge once, keyed by its lower vertex), and the
// midpoints appended to `positions` in face order, edges ab, bc, ca: this fixes the vertex numbering.
void add_midpoints(std::vector<Vec3>& positions, const std::vector<Triangle>& tris, Workspace& w) {
  const size_t nv = positions.size();
  // Every undirected edge of a closed, consistently oriented mesh appears exactly once as a directed
  // half-edge a->b with a < b, so counting those gives each vertex's list of higher neighbours.
  w.start.assign(nv + 1, 0);
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i)
      if (t[i] < t[(i + 1) % 3]) ++w.start[t[i] + 1];
  for (size_t v = 0; v < nv; ++v) w.start[v + 1] += w.start[v];
  const size_t ne = w.start[nv];
  w.nbr.resize(ne);
  w.mid.assign(ne, kUnset);
  w.cursor.assign(w.start.begin(), w.start.end() - 1);
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i)
      if (t[i] < t[(i + 1) % 3]) w.nbr[w.cursor[t[i]]++] = t[(i + 1) % 3];
  for (const Triangle& t : tris)
    for (int i = 0; i < 3; ++i) {
      uint32_t& m = midpoint_slot(w, t[i], t[(i + 1) % 3]);
      if (m != kUnset) continue;
      m = static_cast<uint32_t>(positions.size());
      const Vec3& p = positions[t[i]];
      const Vec3& q = positions[t[(i + 1) % 3]];
      positions.push_back(normalized({p[0] + q[0], p[1] + q[1], p[2] + q[2]}));
    }
}

// One 4-to-1 split in place: appends the midpoints to `positions` and replaces each triangle by its
// four children (triangle f becomes 4f .. 4f+3).
void split(std::vector<Vec3>& positions, std::vector<Triangle>& tris, Workspace& w) {
  const size_t nf = tris.size();
  add_midpoints(positions, tris, w);
  // Expand back to front: children of f land at 4f.., which only overwrites faces already expanded.
  tris.resize(4 * nf);
  for (size_t f = nf; f-- > 0;) {
    const Triangle t = tris[f];
    const uint32_t ab = midpoint_slot(w, t[0], t[1]), bc = midpoint_slot(w, t[1], t[2]), ca = midpoint_slot(w, t[2], t[0]);
    // The three corner triangles and the centre one all keep the parent's orientation.
    tris[4 * f + 0] = {t[0], ab, ca};
    tris[4 * f + 1] = {ab, t[1], bc};
    tris[4 * f + 2] = {ca, bc, t[2]};
    tris[4 * f + 3] = {ab, bc, ca};
  }
}

// The level-0 icosahedron.
void icosahedron(std::vector<Vec3>& positions, std::vector<Triangle>& tris) {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  const Vec3 ico[12] = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                        {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                        {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (const Vec3& p : ico) positions.push_back(normalized(p));
  // Counter-clockwise seen from outside: five around vertex 0, five adjacent, five around 3, five adjacent.
  tris = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
          {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
          {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
          {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
}

}  // namespace

size_t icosphere_vertex_count(int level) {
  check_level(level);
  return 10 * (size_t{1} << (2 * level)) + 2;
}

ScalarMesh make_icosphere(int level) {
  check_level(level);
  ScalarMesh m;
  m.domain = Domain::sphere;
  m.radius = kEarthRadius;
  m.positions.reserve(icosphere_vertex_count(level));
  icosahedron(m.positions, m.triangles);
  m.triangles.reserve(20 * (size_t{1} << (2 * level)));  // final size: no reallocation between levels
  Workspace w;
  for (int l = 0; l < level; ++l) split(m.positions, m.triangles, w);
  m.values.assign(m.positions.size(), 0.0);
  return m;
}

IcosphereGraph make_icosphere_graph(int level) {
  check_level(level);
  IcosphereGraph g;
  const size_t n = icosphere_vertex_count(level);
  reserve_huge_pages(g.positions, n);
  std::vector<Triangle> tris;
  icosahedron(g.positions, tris);
  if (level > 0) tris.reserve(20 * (size_t{1} << (2 * (level - 1))));
  Workspace w;
  for (int l = 0; l + 1 < level; ++l) split(g.positions, tris, w);
  // Each undirected edge of the final mesh is a -> b in one triangle and b -> a in the other:
  // collecting the targets of every directed edge gives each vertex each neighbour once.
  reserve_huge_pages(g.neighbours, n);
  g.neighbours.assign(n, {kUnset, kUnset, kUnset, kUnset, kUnset, kUnset});
  std::vector<uint8_t> degree(n, 0);
  auto edge = [&](uint32_t a, uint32_t b) {
    if (degree[a] >= 6) throw std::logic_error("icosphere: a vertex with more than 6 neighbours");
    g.neighbours[a][degree[a]++] = b;
  };
  if (level == 0) {
    for (const Triangle& t : tris) edge(t[0], t[1]), edge(t[1], t[2]), edge(t[2], t[0]);
  } else {
    // The last split's children (a, x, z), (x, b, y), (z, y, c), (x, y, z), as split() makes them,
    // are only walked for their edges.
    add_midpoints(g.positions, tris, w);
    for (const Triangle& t : tris) {
      const uint32_t a = t[0], b = t[1], c = t[2];
      const uint32_t x = midpoint_slot(w, a, b), y = midpoint_slot(w, b, c), z = midpoint_slot(w, c, a);
      edge(a, x), edge(x, z), edge(z, a);
      edge(x, b), edge(b, y), edge(y, x);
      edge(z, y), edge(y, c), edge(c, z);
      edge(x, y), edge(y, z), edge(z, x);
    }
  }
  for (auto& nb : g.neighbours) std::sort(nb.begin(), nb.end());
  return g;
}

}  // namespace lodglobe
