// Exact geometric sign tests. Every topological decision of the builder (is this triangle folded,
// is this edge locally Delaunay / convex) goes through these, so no decision depends on an epsilon.
// Implemented with CGAL's filtered exact predicates (interval arithmetic, exact fallback).
#pragma once
#include "lodglobe/mesh.hpp"

namespace lodglobe::predicates {

// Sign of the signed area of (a, b, c): +1 counter-clockwise, -1 clockwise, 0 collinear.
int orient2d(const Vec2& a, const Vec2& b, const Vec2& c);

// +1 if d is strictly inside the circle through the counter-clockwise triangle (a, b, c), -1 outside,
// 0 on it.
int incircle(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d);

// Sign of det[b-a, c-a, d-a]: +1 when d lies on the positive side of the plane through (a, b, c)
// (the side its counter-clockwise normal points to).
int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

// Sign of det[a, b, c] = orient3d(origin, a, b, c): +1 when the triangle (a, b, c), seen from outside
// the sphere, is counter-clockwise (its central projection is not folded).
int orient_sphere(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace lodglobe::predicates
