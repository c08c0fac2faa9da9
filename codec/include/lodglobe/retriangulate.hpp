// Filling the polygon of influence after a vertex removal (paper, section 3): a greedy ear-clipping
// triangulation that is valid by construction (no fold-over, no degenerate triangle, decided with
// exact predicates), then diagonal swaps until every new edge is locally Delaunay (plane) or locally
// convex seen from the centre (sphere: the convex-hull property, which for points on a sphere is the
// spherical Delaunay criterion).
#pragma once
#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

// Largest polygon of influence handled; a vertex of higher degree waits (its neighbours' removals
// will lower it). Bounds the work of one removal.
constexpr int kMaxRingSize = 64;

using RingTriangle = std::array<uint8_t, 3>;  // 0-based positions in the ring

// Which ring positions are already joined by an edge of the mesh: bit j of joined[i] is set when
// ring[i] and ring[j] are neighbours (consecutive positions always are). A diagonal that is already
// an edge outside the polygon would make the mesh non-manifold.
using RingAdjacency = std::array<uint64_t, kMaxRingSize>;
static_assert(kMaxRingSize <= 64, "one bit per ring position");

// `ring`: the 1-neighbours of the removed vertex in counter-clockwise order (3-D positions; z = 0
// for the plane). Returns false when no valid triangulation was found: the vertex is not removable
// now.
bool retriangulate(Domain domain, std::span<const Vec3> ring, const RingAdjacency& joined,
                   std::vector<RingTriangle>& out);
// The same with `edge_exists(i, j)` in place of the table (asked once per pair: for tests).
bool retriangulate(Domain domain, std::span<const Vec3> ring,
                   const std::function<bool(int, int)>& edge_exists,
                   std::vector<RingTriangle>& out);

// Whether the interior edge shared by (p, q, r) and (q, p, s) meets the criterion above.
bool edge_is_locally_optimal(Domain domain, const Vec3& p, const Vec3& q, const Vec3& r,
                             const Vec3& s);

// Exact orientation of a triangle as the mesh sees it: counter-clockwise from +z (plane) or from
// outside (sphere).
int triangle_orientation(Domain domain, const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace lodglobe
