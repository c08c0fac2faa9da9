// The only translation unit that includes CGAL's kernel: it is slow to compile.
#include "lodglobe/predicates.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

namespace lodglobe::predicates {
namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using P2 = Kernel::Point_2;
using P3 = Kernel::Point_3;

P2 p2(const Vec2& v) { return P2(v[0], v[1]); }
P3 p3(const Vec3& v) { return P3(v[0], v[1], v[2]); }
int sign_of(CGAL::Sign s) { return s == CGAL::POSITIVE ? 1 : (s == CGAL::NEGATIVE ? -1 : 0); }
}  // namespace

int orient2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return sign_of(CGAL::orientation(p2(a), p2(b), p2(c)));
}

int incircle(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  // CGAL: side_of_oriented_circle is ON_POSITIVE_SIDE when d is inside the circle of a ccw triangle.
  auto s = CGAL::side_of_oriented_circle(p2(a), p2(b), p2(c), p2(d));
  return s == CGAL::ON_POSITIVE_SIDE ? 1 : (s == CGAL::ON_NEGATIVE_SIDE ? -1 : 0);
}

int orient3d(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  // CGAL::orientation(p,q,r,s) is POSITIVE when s is on the positive side of plane (p,q,r) using the
  // left-handed convention "p,q,r,s form a positively oriented tetrahedron", i.e.
  // det[q-p, r-p, s-p] > 0.
  return sign_of(CGAL::orientation(p3(a), p3(b), p3(c), p3(d)));
}

int orient_sphere(const Vec3& a, const Vec3& b, const Vec3& c) {
  // det[a, b, c] = det[a-O, b-O, c-O] = orientation(O, a, b, c).
  return orient3d(Vec3{0, 0, 0}, a, b, c);
}

}  // namespace lodglobe::predicates
