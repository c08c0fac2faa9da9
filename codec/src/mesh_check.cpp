#include "lodglobe/mesh_check.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "lodglobe/retriangulate.hpp"

namespace lodglobe {

std::string validate_mesh(const ScalarMesh& m, bool allow_unused) {
  const size_t n = m.vertex_count();
  if (m.values.size() != n) return "values: " + std::to_string(m.values.size()) + " for " + std::to_string(n) + " vertices";
  for (size_t v = 0; v < n; ++v)
    if (!std::isfinite(m.values[v])) return "vertex " + std::to_string(v) + ": value is not finite";
  // Each triangle on its own, counting every vertex's corners.
  std::vector<size_t> first(n + 1, 0);
  for (size_t f = 0; f < m.triangles.size(); ++f) {
    const Triangle& t = m.triangles[f];
    for (uint32_t v : t)
      if (v >= n) return "triangle " + std::to_string(f) + ": vertex " + std::to_string(v) + " out of range";
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return "triangle " + std::to_string(f) + ": repeated corner";
    if (triangle_orientation(m.domain, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]) <= 0)
      return "triangle " + std::to_string(f) + ": folded or degenerate";
    for (uint32_t v : t) ++first[v + 1];
  }
  // The corners around each vertex, in one array (a vertex's corners are first[v] .. first[v+1]),
  // each as the corner's next two vertices counter-clockwise, sorted by the first of them: corner
  // (v, a, b) stands for the directed edge v -> a, and b is the next neighbour of v after a. Lookups
  // are binary searches in a vertex's few corners: a hash map of every directed edge took a second
  // for a level-7 icosphere, a sixteenth of building its hierarchy.
  for (size_t v = 0; v < n; ++v) first[v + 1] += first[v];
  struct Corner {
    uint32_t a, b;
  };
  std::vector<Corner> corners(first[n]);
  {
    std::vector<size_t> fill(first.begin(), first.end() - 1);
    for (const Triangle& t : m.triangles)
      for (int r = 0; r < 3; ++r) corners[fill[t[r]]++] = Corner{t[(r + 1) % 3], t[(r + 2) % 3]};
  }
  auto by_a = [](const Corner& x, const Corner& y) { return x.a < y.a; };
  for (size_t v = 0; v < n; ++v) std::sort(corners.begin() + long(first[v]), corners.begin() + long(first[v + 1]), by_a);
  // The corner of v whose edge goes to a, or nullptr.
  auto corner = [&](uint32_t v, uint32_t a) -> const Corner* {
    const auto lo = corners.begin() + long(first[v]), hi = corners.begin() + long(first[v + 1]);
    const auto it = std::lower_bound(lo, hi, Corner{a, 0}, by_a);
    return it != hi && it->a == a ? &*it : nullptr;
  };

  size_t edges = 0, boundary = 0;
  for (uint32_t v = 0; v < n; ++v)
    for (size_t i = first[v]; i < first[v + 1]; ++i) {
      const uint32_t a = corners[i].a;
      if (i + 1 < first[v + 1] && corners[i + 1].a == a)
        return "edge " + std::to_string(v) + "-" + std::to_string(a) + ": used twice in one direction";
      const bool has_reverse = corner(a, v) != nullptr;
      if (!has_reverse) ++boundary;
      if (!has_reverse || v < a) ++edges;
    }
  // One fan per vertex: walk backwards (clockwise) from one of its neighbours to a boundary gap or
  // all the way round, then count the corners forwards: a single fan visits all of v's triangles.
  // The neighbour before `a` around v is p with triangle (v, p, a), i.e. a's corner (a, v, p).
  for (uint32_t v = 0; v < n; ++v) {
    const size_t degree = first[v + 1] - first[v];
    if (degree == 0) continue;
    const uint32_t from = corners[first[v]].a;
    uint32_t start = from;
    for (size_t steps = 0; steps < degree; ++steps) {
      const Corner* back = corner(start, v);
      if (!back) break;
      start = back->b;
      if (start == from) break;
    }
    uint32_t cur = start;
    size_t count = 0;
    for (;;) {
      const Corner* c = corner(v, cur);
      if (!c) break;
      ++count;
      cur = c->b;
      if (cur == start || count > degree) break;
    }
    if (count != degree) return "vertex " + std::to_string(v) + ": its triangles do not form one fan";
  }
  size_t used = 0;
  for (size_t v = 0; v < n; ++v) {
    if (first[v + 1] > first[v]) ++used;
    else if (!allow_unused) return "vertex " + std::to_string(v) + ": not used by any triangle";
  }
  const long euler = long(used) - long(edges) + long(m.triangles.size());
  if (m.domain == Domain::sphere) {
    if (boundary) return "sphere mesh has " + std::to_string(boundary) + " boundary edges";
    if (euler != 2) return "sphere mesh has Euler characteristic " + std::to_string(euler) + " (expected 2)";
  } else if (euler != 1) {
    return "planar mesh has Euler characteristic " + std::to_string(euler) + " (expected 1: a disk)";
  }
  return {};
}

}  // namespace lodglobe
