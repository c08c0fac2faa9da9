#include "lodglobe/sphere_lattice.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>

#include "lodglobe/huge_pages.hpp"
#include "lodglobe/icosphere.hpp"

namespace lodglobe {

bool LatticePoints::grid_supported(const PositionGrid& grid) {
  return grid.bits >= 4 && grid.bits <= 21 && grid == PositionGrid::for_sphere(grid.bits);
}

LatticePoints::LatticePoints(int level, const PositionGrid& grid) : level_(level), grid_(grid) {
  if (level < 0 || level > kMaxIcosphereLevel)
    throw InputError("lattice: icosphere level " + std::to_string(level) + " is outside 0.." +
                     std::to_string(kMaxIcosphereLevel));
  if (!grid_supported(grid))
    throw InputError("lattice: the position grid is not the sphere's grid with at most 21 bits");
  IcosphereGraph ico = make_icosphere_graph(level);
  snap_positions(ico.positions, grid);
  neighbours_ = std::move(ico.neighbours);
  reserve_huge_pages(points_, ico.positions.size());
  points_.resize(ico.positions.size());
  for (size_t i = 0; i < ico.positions.size(); ++i) {
    // The check guards the 2^-24 argument of the header.
    if (!to_lattice(ico.positions[i], points_[i])) throw InputError("lattice: a grid coordinate is not a multiple of 2^-24");
  }
  // Two points can share a grid point only when they lie within a cell's diagonal (s sqrt 3, s the
  // grid step) of each other, and the closest points of an icosphere are the ends of its shortest
  // edge. When even that edge is longer than four diagonals, after snapping, they cannot; otherwise
  // the table is built now, and it finds and reports any two that do. (Skipping the table spares a
  // decoder 25 MB at level 8, and 80-100 ms of first touches on a VM where a page fault costs ~9 us.)
  int64_t shortest = INT64_MAX;
  for (uint32_t a = 0; a < points_.size(); ++a)
    for (uint32_t b : neighbours_[a])
      if (b != UINT32_MAX && b > a) shortest = std::min(shortest, squared_distance(points_[a], points_[b]));
  const double diagonal = double(grid.delta()) * kLatticeScale * std::sqrt(3.0);
  if (double(shortest) <= 16 * diagonal * diagonal) build_table();
}

bool LatticePoints::to_lattice(const Vec3& p, LatticePoint& x) {
  for (int c = 0; c < 3; ++c) {
    // Exact: a power-of-two scaling.
    const double sc = p[c] * kLatticeScale;
    if (!(std::abs(sc) <= kLatticeScale) || sc != std::nearbyint(sc)) return false;
    x[c] = int32_t(sc);
  }
  return true;
}

int64_t LatticePoints::squared_distance(const LatticePoint& a, const LatticePoint& b) {
  // |coordinates| <= 2^24: each square below 2^50, the sum exact in 64 bits.
  const int64_t dx = int64_t(a[0]) - b[0], dy = int64_t(a[1]) - b[1], dz = int64_t(a[2]) - b[2];
  return dx * dx + dy * dy + dz * dz;
}

void LatticePoints::build_table() const {
  std::call_once(table_once_, [&] {
    // An open-addressing hash table at most half full (one or two cache misses a look-up).
    int table_bits = 1;
    while ((size_t(1) << table_bits) < 2 * points_.size()) ++table_bits;
    std::vector<uint64_t> keys(size_t(1) << table_bits, kNoKey);
    std::vector<uint32_t> ids(size_t(1) << table_bits, 0);
    const int shift = 64 - table_bits;
    for (size_t i = 0; i < points_.size(); ++i) {
      const uint64_t key = grid_key(grid_.quantize(position(uint32_t(i))));
      size_t slot = size_t((key * 0x9E3779B97F4A7C15ull) >> shift);
      while (keys[slot] != kNoKey) {
        if (keys[slot] == key)
          throw InputError("lattice: two level-" + std::to_string(level_) + " points snap to one grid point; use more --position-bits");
        slot = (slot + 1) & (keys.size() - 1);
      }
      keys[slot] = key;
      ids[slot] = uint32_t(i);
    }
    table_shift_ = shift;
    table_keys_ = std::move(keys);
    table_ids_ = std::move(ids);
  });
}

int64_t LatticePoints::find(const Vec3& p) const {
  build_table();
  const auto q = grid_.quantize(p);
  if (grid_.dequantize(q) != p) return -1;
  const uint64_t key = grid_key(q);
  for (size_t slot = size_t((key * 0x9E3779B97F4A7C15ull) >> table_shift_);; slot = (slot + 1) & (table_keys_.size() - 1)) {
    if (table_keys_[slot] == key) return int64_t(table_ids_[slot]);
    if (table_keys_[slot] == kNoKey) return -1;
  }
}

int64_t LatticePoints::find_near(const Vec3& p, uint32_t hint) const {
  LatticePoint x;
  if (!to_lattice(p, x) || points_.empty()) return -1;  // no point is there
  uint32_t at = hint < points_.size() ? hint : 0;
  int64_t best = squared_distance(points_[at], x);
  for (uint32_t i = 0; i < 12 && i < points_.size(); ++i)
    if (const int64_t d = squared_distance(points_[i], x); d < best) {
      best = d;
      at = i;
    }
  // Each step strictly decreases the distance, so the walk ends.
  while (best > 0) {
    uint32_t next = at;
    for (uint32_t u : neighbours_[at])
      if (u != UINT32_MAX)
        if (const int64_t d = squared_distance(points_[u], x); d < best) {
          best = d;
          next = u;
        }
    if (next == at) return find(p);  // a local minimum other than p: not a point, or a detour needed
    at = next;
  }
  return int64_t(at);
}

std::shared_ptr<const LatticePoints> LatticePoints::get(int level, const PositionGrid& grid) {
  // Kept for the life of the process: a server makes a decoder per cold request, and generating
  // a level-8 lattice (~0.3 s) each time would cost more than most decodes. The cache holds one
  // lattice per (level, bits) a process has met — the data sets it serves.
  static std::mutex mutex;
  static std::map<std::pair<int, int>, std::shared_ptr<const LatticePoints>> cache;
  if (!grid_supported(grid)) throw InputError("lattice: the position grid is not the sphere's grid with at most 21 bits");
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[{level, grid.bits}];
  if (!slot) slot = std::make_shared<const LatticePoints>(level, grid);
  return slot;
}

// ---------------------------------------------------------------------------------------------

LatticePresence::LatticePresence(uint32_t size) : size_(size), absent_(size), top_bit_(0), present_(size, 0) {
  while ((uint64_t(1) << (top_bit_ + 1)) <= size) ++top_bit_;
  // Every point absent: node i covers (i - lowbit(i), i], so it holds lowbit(i), capped at size.
  tree_.resize(size_t(size) + 1);
  for (uint32_t i = 1; i <= size; ++i) tree_[i] = i & (~i + 1);
}

void LatticePresence::set_present(uint32_t id) {
  present_[id] = 1;
  --absent_;
  for (uint32_t i = id + 1; i <= size_; i += i & (~i + 1)) --tree_[i];
}

bool LatticePresence::set_present_all(std::span<const uint32_t> ids) {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] >= size_ || present_[ids[i]]) {
      for (size_t j = 0; j < i; ++j) present_[ids[j]] = 0;  // undo
      return false;
    }
    present_[ids[i]] = 1;
  }
  absent_ -= uint32_t(ids.size());
  // Node i covers (i - lowbit(i), i]: each node passes its sum on to its parent i + lowbit(i).
  for (uint32_t i = 1; i <= size_; ++i) tree_[i] = present_[i - 1] ? 0 : 1;
  for (uint32_t i = 1; i <= size_; ++i) {
    const uint32_t parent = i + (i & (~i + 1));
    if (parent <= size_) tree_[parent] += tree_[i];
  }
  return true;
}

uint32_t LatticePresence::absent_rank(uint32_t id) const {
  uint32_t s = 0;
  for (uint32_t i = id; i > 0; i -= i & (~i + 1)) s += tree_[i];
  return s;
}

uint32_t LatticePresence::absent_select(uint32_t rank) const {
  // Descend the implicit tree: the largest prefix whose absent count is <= rank.
  uint32_t pos = 0;
  for (int b = top_bit_; b >= 0; --b) {
    const uint32_t next = pos + (uint32_t(1) << b);
    if (next <= size_ && tree_[next] <= rank) {
      pos = next;
      rank -= tree_[next];
    }
  }
  return pos;  // 0-based id of the (rank)-th absent point
}

// ---------------------------------------------------------------------------------------------

namespace exact {
namespace {
__extension__ typedef __int128 i128;  // GCC, Clang and Emscripten all have it
int sign(i128 x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }
// |coordinates| <= 2^26 (differences of points): each product of two is below 2^52 and each 2x2
// minor below 2^53, so both are exact in double. Only the last products and their sum round; a
// sum larger than its error bound has the right sign (a static filter, which is what makes this
// cheap in WebAssembly, where 128-bit products are library calls), and the rest are computed
// exactly in 128-bit integers.
int det3(int64_t ax, int64_t ay, int64_t az, int64_t bx, int64_t by, int64_t bz, int64_t cx, int64_t cy, int64_t cz) {
  const double m0 = double(by) * double(cz) - double(bz) * double(cy);
  const double m1 = double(bx) * double(cz) - double(bz) * double(cx);
  const double m2 = double(bx) * double(cy) - double(by) * double(cx);
  const double t0 = double(ax) * m0, t1 = double(ay) * m1, t2 = double(az) * m2;
  const double d = t0 - t1 + t2;
  // Three roundings of products and two of sums, each at most 2^-53 of a value below the sum of
  // magnitudes: 2^-50 of it bounds them all.
  const double bound = (std::abs(t0) + std::abs(t1) + std::abs(t2)) * 0x1p-50;
  if (d > bound) return 1;
  if (d < -bound) return -1;
  const i128 e = i128(ax) * (by * cz - bz * cy) - i128(ay) * (bx * cz - bz * cx) + i128(az) * (bx * cy - by * cx);
  return sign(e);
}
}  // namespace

int orient_sphere(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c) {
  return det3(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]);
}

int orient3d(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c, const LatticePoint& d) {
  return det3(int64_t(b[0]) - a[0], int64_t(b[1]) - a[1], int64_t(b[2]) - a[2], int64_t(c[0]) - a[0],
              int64_t(c[1]) - a[1], int64_t(c[2]) - a[2], int64_t(d[0]) - a[0], int64_t(d[1]) - a[1],
              int64_t(d[2]) - a[2]);
}
}  // namespace exact

}  // namespace lodglobe
