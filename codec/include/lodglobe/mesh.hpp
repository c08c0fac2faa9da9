// The plain indexed mesh with one scalar per vertex that every part of lodglobe exchanges.
// Inputs produce it, the builder consumes it, the refiner yields it, the writers write it.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

namespace lodglobe {

using Vec3 = std::array<double, 3>;
using Vec2 = std::array<double, 2>;
using Triangle = std::array<uint32_t, 3>;

// A sphere mesh has unit-length positions (the physical radius is metadata); a plane mesh has z = 0.
enum class Domain : uint8_t { plane = 0, sphere = 1 };

inline const char* to_string(Domain d) { return d == Domain::sphere ? "sphere" : "plane"; }

// The axis of a point's largest |coordinate| (ties: the lower axis): the cube-map face a direction
// falls on, with its sign. For Vec3 and for integer lattice points.
template <class Point>
int dominant_axis(const Point& p) {
  int a = 0;
  for (int i = 1; i < 3; ++i)
    if (std::abs(p[i]) > std::abs(p[a])) a = i;
  return a;
}

struct ScalarMesh {
  Domain domain = Domain::sphere;
  double radius = 1.0;                 // physical radius of the sphere in metres (1 for planes)
  std::vector<Vec3> positions;         // sphere: unit vectors; plane: (x, y, 0)
  std::vector<Triangle> triangles;     // counter-clockwise seen from outside (sphere) or from +z (plane)
  std::vector<double> values;          // one scalar per vertex, never NaN
  std::vector<uint8_t> keep;           // optional user mask: 1 = feature vertex (locked); empty = none

  size_t vertex_count() const { return positions.size(); }
  size_t triangle_count() const { return triangles.size(); }
};

// Bad input from the user (a file, a flag, a value): the message says what, where and what to do.
// The CLI prints it on one line and exits with status 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace lodglobe
