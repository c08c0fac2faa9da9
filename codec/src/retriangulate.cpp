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
  const std::function<bool(int, int)>& edge_exists;

  int orient(int a, int b, int c) const { return triangle_orientation(domain, ring[a], ring[b], ring[c]); }

  // Is the corner `b` of the current polygon (a, b, c) an ear: convex, empty, and its diagonal new?
  bool is_ear(const std::vector<int>& poly, size_t i) const {
    const size_t n = poly.size();
    const int a = poly[(i + n - 1) % n], b = poly[i], c = poly[(i + 1) % n];
    if (orient(a, b, c) <= 0) return false;
    for (size_t j = 0; j < n; ++j) {
      const int p = poly[j];
      if (p == a || p == b || p == c) continue;
      // Inside or on the closed triangle: not an ear (a vertex on the diagonal would make the two
      // parts degenerate).
      if (orient(a, b, p) >= 0 && orient(b, c, p) >= 0 && orient(c, a, p) >= 0) return false;
    }
    if (n > 3 && edge_exists(a, c)) return false;
    return true;
  }
};

}  // namespace

bool retriangulate(Domain domain, std::span<const Vec3> ring,
                   const std::function<bool(int, int)>& edge_exists,
                   std::vector<RingTriangle>& out) {
  out.clear();
  const int l = int(ring.size());
  if (l < 3 || l > kMaxRingSize) return false;
  Filler f{domain, ring, edge_exists};

  // Greedy ear clipping. Among the ears, take the one whose new diagonal is shortest (the paper's
  // local greedy choice); ties go to the lowest position, so the result is deterministic.
  std::vector<int> poly(l);
  for (int i = 0; i < l; ++i) poly[i] = i;
  auto dist2 = [&](int a, int b) {
    double d = 0;
    for (int c = 0; c < 3; ++c) d += (ring[a][c] - ring[b][c]) * (ring[a][c] - ring[b][c]);
    return d;
  };
  while (poly.size() > 3) {
    const size_t n = poly.size();
    size_t best = n;
    double best_len = 0;
    for (size_t i = 0; i < n; ++i) {
      if (!f.is_ear(poly, i)) continue;
      const double len = dist2(poly[(i + n - 1) % n], poly[(i + 1) % n]);
      if (best == n || len < best_len) {
        best = i;
        best_len = len;
      }
    }
    if (best == n) return false;
    out.push_back(RingTriangle{uint8_t(poly[(best + n - 1) % n]), uint8_t(poly[best]),
                               uint8_t(poly[(best + 1) % n])});
    poly.erase(poly.begin() + long(best));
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
          if (f.orient(r, p, s) > 0 && f.orient(s, q, r) > 0 && !edge_exists(r, s)) {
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
