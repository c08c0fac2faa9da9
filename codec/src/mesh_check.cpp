#include "lodglobe/mesh_check.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "lodglobe/retriangulate.hpp"

namespace lodglobe {

std::string validate_mesh(const ScalarMesh& m, bool allow_unused) {
  const size_t n = m.vertex_count();
  if (m.values.size() != n) return "values: " + std::to_string(m.values.size()) + " for " + std::to_string(n) + " vertices";
  for (size_t v = 0; v < n; ++v)
    if (!std::isfinite(m.values[v])) return "vertex " + std::to_string(v) + ": value is not finite";
  std::unordered_map<uint64_t, int> directed;
  directed.reserve(m.triangles.size() * 3);
  std::vector<uint32_t> degree(n, 0);
  for (size_t f = 0; f < m.triangles.size(); ++f) {
    const Triangle& t = m.triangles[f];
    for (uint32_t v : t)
      if (v >= n) return "triangle " + std::to_string(f) + ": vertex " + std::to_string(v) + " out of range";
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) return "triangle " + std::to_string(f) + ": repeated corner";
    if (triangle_orientation(m.domain, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]) <= 0)
      return "triangle " + std::to_string(f) + ": folded or degenerate";
    for (int e = 0; e < 3; ++e) {
      const uint64_t key = (uint64_t(t[e]) << 32) | t[(e + 1) % 3];
      if (++directed[key] > 1)
        return "edge " + std::to_string(t[e]) + "-" + std::to_string(t[(e + 1) % 3]) + ": used twice in one direction";
      ++degree[t[e]];
    }
  }
  size_t edges = 0, boundary = 0;
  for (const auto& [key, count] : directed) {
    const uint64_t rev = (key << 32) | (key >> 32);
    const bool has_rev = directed.count(rev) != 0;
    if (!has_rev) ++boundary;
    if (!has_rev || key < rev) ++edges;
  }
  // One fan per vertex: around a vertex, the number of boundary gaps is at most one and the
  // triangles are connected. Counted through "next" links of the corners.
  std::unordered_map<uint64_t, uint32_t> next_of;  // (v, a) -> b for corner (v, a, b)
  next_of.reserve(m.triangles.size() * 3);
  for (const Triangle& t : m.triangles)
    for (int r = 0; r < 3; ++r) next_of[(uint64_t(t[r]) << 32) | t[(r + 1) % 3]] = t[(r + 2) % 3];
  std::vector<uint32_t> seen(n, 0);
  for (const Triangle& t : m.triangles)
    for (int r = 0; r < 3; ++r) {
      const uint32_t v = t[r];
      if (seen[v]) continue;
      seen[v] = 1;
      // Walk backwards (clockwise) to a boundary gap or all the way round, then count the corners
      // forwards: a single fan visits all of v's triangles. The predecessor of a around v is p with
      // triangle (v, p, a), i.e. the corner (a, v, p).
      const uint32_t first = t[(r + 1) % 3];
      uint32_t start = first;
      for (uint32_t steps = 0; steps < degree[v]; ++steps) {
        auto it = next_of.find((uint64_t(start) << 32) | v);
        if (it == next_of.end()) break;
        start = it->second;
        if (start == first) break;
      }
      uint32_t cur = start, count = 0;
      for (;;) {
        auto it = next_of.find((uint64_t(v) << 32) | cur);
        if (it == next_of.end()) break;
        ++count;
        cur = it->second;
        if (cur == start || count > degree[v]) break;
      }
      if (count != degree[v]) return "vertex " + std::to_string(v) + ": its triangles do not form one fan";
    }
  if (!allow_unused)
    for (size_t v = 0; v < n; ++v)
      if (degree[v] == 0) return "vertex " + std::to_string(v) + ": not used by any triangle";
  size_t used = 0;
  for (size_t v = 0; v < n; ++v) used += degree[v] ? 1 : 0;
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
