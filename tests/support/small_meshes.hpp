// Small deterministic meshes for the unit tests.
#pragma once
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <type_traits>
#include <vector>

#include "lodglobe/icosphere.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe::testing {

// Portable uniform in [0, 1) from a 64-bit engine (std::uniform_real_distribution is not
// specified bit-for-bit across standard libraries).
inline double uniform01(std::mt19937_64& rng) { return double(rng() >> 11) * 0x1.0p-53; }

// The level-L icosphere with values f(p), or f(p, i) for the i-th vertex at p.
template <class F>
ScalarMesh icosphere_with(int level, F f) {
  ScalarMesh m = make_icosphere(level);
  for (size_t i = 0; i < m.positions.size(); ++i) {
    if constexpr (std::is_invocable_v<F, const Vec3&>) m.values[i] = f(m.positions[i]);
    else m.values[i] = f(m.positions[i], i);
  }
  return m;
}

// An nx x ny grid on [0,1]^2, interior vertices jittered by up to `jitter` cells (boundary
// vertices stay on the boundary), each cell split along alternating diagonals, values f(x, y).
inline ScalarMesh grid_mesh(int nx, int ny, const std::function<double(double, double)>& f,
                            double jitter = 0, uint64_t seed = 1) {
  std::mt19937_64 rng(seed);
  ScalarMesh m;
  m.domain = Domain::plane;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      double x = double(i) / (nx - 1), y = double(j) / (ny - 1);
      if (i > 0 && i < nx - 1) x += jitter * (2 * uniform01(rng) - 1) / (nx - 1);
      if (j > 0 && j < ny - 1) y += jitter * (2 * uniform01(rng) - 1) / (ny - 1);
      m.positions.push_back({x, y, 0});
      m.values.push_back(f(x, y));
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      const uint32_t a = uint32_t(j * nx + i), b = a + 1, c = a + uint32_t(nx), d = c + 1;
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

// An n x n jittered grid with a smooth bump plus a ridge, or random values when `random_values`.
inline ScalarMesh jittered_grid(int n, uint64_t seed, bool random_values = false) {
  std::mt19937_64 values_rng(seed ^ 0x9E3779B97F4A7C15ull);
  return grid_mesh(
      n, n,
      [&](double x, double y) {
        return random_values ? 200 * uniform01(values_rng) - 100
                             : 50 * std::exp(-8 * ((x - .4) * (x - .4) + (y - .6) * (y - .6))) +
                                   30 * std::tanh(12 * (x + y - 1));
      },
      0.3, seed);
}

}  // namespace lodglobe::testing
