#include "lodglobe/retriangulate.hpp"

#include "lodglobe/predicates.hpp"

namespace lodglobe {

int triangle_orientation(Domain domain, const Vec3& a, const Vec3& b, const Vec3& c) {
  if (domain == Domain::plane)
    return predicates::orient2d(Vec2{a[0], a[1]}, Vec2{b[0], b[1]}, Vec2{c[0], c[1]});
  return predicates::orient_sphere(a, b, c);
}

bool edge_is_locally_optimal(Domain domain, const Vec3& p, const Vec3& q, const Vec3& r,
                             const Vec3& s) {
  if (domain == Domain::plane)
    return predicates::incircle(Vec2{p[0], p[1]}, Vec2{q[0], q[1]}, Vec2{r[0], r[1]},
                                Vec2{s[0], s[1]}) <= 0;
  // Convex seen from the centre: s must not lie on the outer side of the plane of (p, q, r).
  return predicates::orient3d(p, q, r, s) <= 0;
}

namespace {

struct Filler {
  Domain domain;
  std::span<const Vec3> ring;
  const RingAdjacency& joined;

  int orient(int a, int b, int c) const { return triangle_orientation(domain, ring[a], ring[b], ring[c]); }
  bool edge_exists(int a, int b) const { return (joined[size_t(a)] >> b) & 1; }
};

}  // namespace

bool retriangulate(Domain domain, std::span<const Vec3> ring,
                   const std::function<bool(int, int)>& edge_exists,
                   std::vector<RingTriangle>& out) {
  RingAdjacency joined{};
  const int l = int(ring.size());
  if (l < 3 || l > kMaxRingSize) return out.clear(), false;
  for (int i = 0; i < l; ++i)
    for (int j = 0; j < l; ++j)
      if (i != j && edge_exists(i, j)) joined[size_t(i)] |= uint64_t(1) << j;
  return retriangulate(domain, ring, joined, out);
}

bool retriangulate(Domain domain, std::span<const Vec3> ring, const RingAdjacency& joined,
                   std::vector<RingTriangle>& out) {
  out.clear();
  const int l = int(ring.size());
  if (l < 3 || l > kMaxRingSize) return false;
  const Filler f{domain, ring, joined};

  // Greedy ear clipping. Among the ears, take the one whose new diagonal is shortest (the paper's
  // local greedy choice); ties go to the lowest position, so the result is deterministic.
  // A corner b of the current polygon (a, b, c) is an ear when it is strictly convex, no other
  // corner lies inside or on the closed triangle (a corner on the diagonal would make the two
  // parts degenerate), and the diagonal (a, c) is new. Only corners that are not strictly convex
  // need the containment test: in a simple polygon, a triangle (a, b, c) at a convex corner that
  // holds other corners holds one that is reflex or flat too (the polygon's outside reaches in
  // there, and where it turns back it makes such a corner) — so the test looks at the few reflex
  // corners instead of all, O(l^2) orientations per hole instead of O(l^3).
  std::array<int, kMaxRingSize> poly;
  std::array<int8_t, kMaxRingSize> turn;  // orientation of (previous, this, next) corner
  for (int i = 0; i < l; ++i) poly[size_t(i)] = i;
  auto dist2 = [&](int a, int b) {
    double d = 0;
    for (int c = 0; c < 3; ++c) d += (ring[a][c] - ring[b][c]) * (ring[a][c] - ring[b][c]);
    return d;
  };
  size_t n = size_t(l);
  auto corner = [&](size_t i) { return poly[i % n]; };
  auto turn_at = [&](size_t i) { return int8_t(f.orient(corner(i + n - 1), poly[i], corner(i + 1))); };
  for (size_t i = 0; i < n; ++i) turn[i] = turn_at(i);
  while (n > 3) {
    size_t best = n;
    double best_len = 0;
    for (size_t i = 0; i < n; ++i) {
      if (turn[i] <= 0) continue;
      const int a = corner(i + n - 1), b = poly[i], c = corner(i + 1);
      bool empty = true;
      for (size_t j = 0; j < n && empty; ++j) {
        if (turn[j] > 0) continue;
        const int p = poly[j];
        if (p == a || p == b || p == c) continue;
        if (f.orient(a, b, p) >= 0 && f.orient(b, c, p) >= 0 && f.orient(c, a, p) >= 0) empty = false;
      }
      if (!empty || f.edge_exists(a, c)) continue;
      const double len = dist2(a, c);
      if (best == n || len < best_len) {
        best = i;
        best_len = len;
      }
    }
    if (best == n) return false;
    out.push_back(RingTriangle{uint8_t(corner(best + n - 1)), uint8_t(poly[best]), uint8_t(corner(best + 1))});
    // Remove the corner; only its two neighbours' turns change.
    for (size_t i = best; i + 1 < n; ++i) poly[i] = poly[i + 1], turn[i] = turn[i + 1];
    --n;
    const size_t before = (best + n - 1) % n, after = best % n;
    turn[before] = turn_at(before);
    turn[after] = turn_at(after);
  }
  if (f.orient(poly[0], poly[1], poly[2]) <= 0) return false;
  out.push_back(RingTriangle{uint8_t(poly[0]), uint8_t(poly[1]), uint8_t(poly[2])});

  // Lawson swaps on the interior diagonals. Each swap strictly improves a global measure (the lifted
  // / enclosed volume), so the loop ends; the cap is a guard, not a tolerance.
  const int max_swaps = 4 * l * l;
  int swaps = 0;
  bool changed = true;
  while (changed && swaps < max_swaps) {
    changed = false;
    for (size_t t1 = 0; t1 < out.size() && !changed; ++t1) {
      for (int e = 0; e < 3 && !changed; ++e) {
        const int p = out[t1][e], q = out[t1][(e + 1) % 3], r = out[t1][(e + 2) % 3];
        // The other triangle on edge (p, q) holds it as (q, p, s).
        for (size_t t2 = 0; t2 < out.size(); ++t2) {
          if (t2 == t1) continue;
          int s = -1;
          for (int g = 0; g < 3; ++g)
            if (out[t2][g] == q && out[t2][(g + 1) % 3] == p) s = out[t2][(g + 2) % 3];
          if (s < 0) continue;
          if (edge_is_locally_optimal(domain, ring[p], ring[q], ring[r], ring[s])) break;
          // Swap to (r, s) if both new triangles stay valid and (r, s) is not already an edge.
          if (f.orient(r, p, s) > 0 && f.orient(s, q, r) > 0 && !f.edge_exists(r, s)) {
            out[t1] = RingTriangle{uint8_t(r), uint8_t(p), uint8_t(s)};
            out[t2] = RingTriangle{uint8_t(s), uint8_t(q), uint8_t(r)};
            changed = true;
            ++swaps;
          }
          break;
        }
      }
    }
  }
  return true;
}

}  // namespace lodglobe
