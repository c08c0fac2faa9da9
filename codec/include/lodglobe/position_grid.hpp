// The position grid of a stream: every vertex position the builder, the encoder and every decoder
// use is a point of this grid, so they all compute the same matrices and no decoder can drift from
// the server. The grid is Draco's explicit quantization grid (origin, cube side `range`, `bits`
// per axis), and dequantize() reproduces Draco's decoder arithmetic in float — so the base mesh,
// stored with Draco, decodes to exactly these coordinates, and a record's integer position
// dequantizes to exactly the value the builder used.
#pragma once
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe {

struct PositionGrid {
  int bits = 16;
  std::array<float, 3> origin{-1.0f, -1.0f, -1.0f};
  float range = 2.0f;

  // Sphere data: the cube [-1, 1]^3. Plane data: the bounding square of the positions.
  static PositionGrid for_sphere(int bits);
  static PositionGrid for_positions(std::span<const Vec3> positions, int bits);

  int32_t max_q() const { return int32_t((uint32_t(1) << bits) - 1); }
  float delta() const { return range / float(max_q()); }  // as Draco's Dequantizer::Init
  std::array<int32_t, 3> quantize(const Vec3& p) const {
    std::array<int32_t, 3> q;
    const double d = double(delta());
    for (int c = 0; c < 3; ++c) {
      const double x = std::floor((p[c] - double(origin[c])) / d + 0.5);
      q[c] = int32_t(x < 0 ? 0 : (x > max_q() ? max_q() : x));
    }
    return q;
  }
  double dequantize(int axis, int32_t q) const {
    // Draco: float(q) * delta, then + origin, each rounded to float.
    const float scaled = float(q) * delta();
    return double(scaled + origin[axis]);
  }
  Vec3 dequantize(const std::array<int32_t, 3>& q) const {
    return Vec3{dequantize(0, q[0]), dequantize(1, q[1]), dequantize(2, q[2])};
  }
  // The grid point nearest to p (with the dequantized coordinates as Draco returns them).
  Vec3 snap(const Vec3& p) const {
    auto q = quantize(p);
    // quantize works in double; make sure the chosen integer is the nearest in the float
    // arithmetic too (they can differ by one at a rounding boundary).
    for (int c = 0; c < 3; ++c) {
      double best = std::abs(dequantize(c, q[c]) - p[c]);
      for (int32_t alt : {q[c] - 1, q[c] + 1}) {
        if (alt < 0 || alt > max_q()) continue;
        const double e = std::abs(dequantize(c, alt) - p[c]);
        if (e < best) best = e, q[c] = alt;
      }
    }
    return dequantize(q);
  }
  bool operator==(const PositionGrid&) const = default;
};

// Snaps every position to the grid (the quantization done once, before the build).
void snap_positions(std::vector<Vec3>& positions, const PositionGrid& grid);

}  // namespace lodglobe
