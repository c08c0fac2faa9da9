// Small deterministic meshes for the unit tests.
#pragma once
#include <cstdint>
#include <random>
#include <vector>

#include "lodglobe/mesh.hpp"

namespace lodglobe::testing {

// Portable uniform in [0, 1) from a 64-bit engine (std::uniform_real_distribution is not
// specified bit-for-bit across standard libraries).
inline double uniform01(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

// An n x n jittered grid on [0,1]^2 (boundary vertices on the boundary), split along alternating
// diagonals; values from a smooth bump plus a ridge, or random when `random_values`.
inline ScalarMesh jittered_grid(int n, uint64_t seed, bool random_values = false) {
  std::mt19937_64 rng(seed);
  ScalarMesh m;
  m.domain = Domain::plane;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double x = double(i) / (n - 1), y = double(j) / (n - 1);
      const double h = 0.3 / (n - 1);
      if (i > 0 && i < n - 1) x += h * (2 * uniform01(rng) - 1);
      if (j > 0 && j < n - 1) y += h * (2 * uniform01(rng) - 1);
      m.positions.push_back({x, y, 0});
      m.values.push_back(random_values ? 200 * uniform01(rng) - 100
                                       : 50 * std::exp(-8 * ((x - .4) * (x - .4) + (y - .6) * (y - .6))) +
                                             30 * std::tanh(12 * (x + y - 1)));
    }
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const uint32_t a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      if ((i + j) % 2 == 0) {
        m.triangles.push_back({a, b, d});
        m.triangles.push_back({a, d, c});
      } else {
        m.triangles.push_back({a, b, c});
        m.triangles.push_back({b, d, c});
      }
    }
  return m;
}

}  // namespace lodglobe::testing
