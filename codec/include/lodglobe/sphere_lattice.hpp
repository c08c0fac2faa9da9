// The icosphere lattice of a stream built with --icosphere L. Every vertex of such a stream is a
// point of the level-L icosphere snapped to the position grid, and both ends of the stream can
// generate those points. So a record names its vertex by the rank of its point among the lattice
// points not yet present — about log2(n - N) bits, and exact — instead of a seed face and a
// quantized position residual (FORMAT.md, "Records on a lattice").
//
// The lattice also gives exact geometry: on the sphere's grid (origin -1, range 2) every
// coordinate is a multiple of 2^-24 (Draco's float dequantization, Sterbenz), so the points have
// integer coordinates below 2^25 and orientation tests on them are exact in 128-bit integers. The
// decoder uses them to find the triangle a new point falls in and to predict its polygon of
// influence, with no epsilon and the same answer on every machine and in WebAssembly.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <vector>

#include "lodglobe/mesh.hpp"
#include "lodglobe/position_grid.hpp"

namespace lodglobe {

// Exact integer coordinates: position * 2^24.
using LatticePoint = std::array<int32_t, 3>;
inline constexpr double kLatticeScale = 16777216.0;  // 2^24

// The immutable part, shared by every decoder of the same lattice (the server decodes many
// requests from one data set): the points and a lookup from grid position to lattice id.
class LatticePoints {
 public:
  // Throws InputError when the level is out of range or the grid cannot carry the lattice exactly
  // (not the sphere's grid, or more than 21 bits).
  LatticePoints(int level, const PositionGrid& grid);
  // The shared instance for (level, grid), generated on first use.
  static std::shared_ptr<const LatticePoints> get(int level, const PositionGrid& grid);
  // Whether a stream on this grid can use a lattice at all (what the constructor checks first).
  static bool grid_supported(const PositionGrid& grid);

  int level() const { return level_; }
  uint32_t size() const { return uint32_t(points_.size()); }
  const LatticePoint& point(uint32_t id) const { return points_[id]; }
  Vec3 position(uint32_t id) const {
    const LatticePoint& q = points_[id];
    return {double(q[0]) / kLatticeScale, double(q[1]) / kLatticeScale, double(q[2]) / kLatticeScale};
  }
  // The lattice id of a grid position, or -1 when p is not a lattice point. The first call builds
  // a lookup table of every point (25 MB at level 8): for the encoder, which looks up each vertex.
  int64_t find(const Vec3& p) const;
  // The same for a few look-ups (a decoder's base vertices) without the table: a walk on the
  // icosphere graph from `hint` (or the nearest icosahedron vertex), each step to the neighbour
  // nearest p in exact integer distance; find() when the walk stops short of p. Successive
  // look-ups of nearby points pass the previous answer as the hint.
  int64_t find_near(const Vec3& p, uint32_t hint) const;
  // The point's neighbours in the level-L icosphere, ascending (5 or 6; unused slots hold
  // UINT32_MAX).
  const std::array<uint32_t, 6>& neighbours(uint32_t id) const { return neighbours_[id]; }
  std::span<const std::array<uint32_t, 6>> all_neighbours() const { return neighbours_; }  // by id

 private:
  int level_;
  PositionGrid grid_;
  std::vector<LatticePoint> points_;
  std::vector<std::array<uint32_t, 6>> neighbours_;
  static constexpr uint64_t kNoKey = ~uint64_t(0);
  static int64_t squared_distance(const LatticePoint& a, const LatticePoint& b);
  // p * 2^24 when every coordinate is an integer of at most 2^24 in magnitude (a grid position).
  static bool to_lattice(const Vec3& p, LatticePoint& x);
  static uint64_t grid_key(const std::array<int32_t, 3>& q) {
    return uint64_t(q[0]) | uint64_t(q[1]) << 21 | uint64_t(q[2]) << 42;
  }
  // Grid position -> id, built by the first find() (or by the constructor when points might share
  // a grid point, which it then reports).
  void build_table() const;
  mutable std::once_flag table_once_;
  mutable int table_shift_ = 63;
  mutable std::vector<uint64_t> table_keys_;  // packed grid coordinates (kNoKey: empty slot)
  mutable std::vector<uint32_t> table_ids_;
};

// Which lattice points are present, with ranks among the absent ones (a Fenwick tree of absent
// counts): rank and select in O(log n).
class LatticePresence {
 public:
  explicit LatticePresence(uint32_t size);
  uint32_t size() const { return size_; }
  bool present(uint32_t id) const { return present_[id] != 0; }
  std::span<const uint8_t> present_flags() const { return present_; }  // by id: nonzero = present
  uint32_t absent_count() const { return absent_; }
  void set_present(uint32_t id);         // id must be absent
  // Many at once, in O(size): the tree is rebuilt. Returns false (and changes nothing) when an id
  // is out of range, present already, or repeated.
  bool set_present_all(std::span<const uint32_t> ids);
  uint32_t absent_rank(uint32_t id) const;  // absent ids below id
  uint32_t absent_select(uint32_t rank) const;  // the absent id with that rank (rank < absent_count)

 private:
  uint32_t size_, absent_;
  int top_bit_;
  std::vector<uint32_t> tree_;  // 1-based Fenwick tree of absent counts
  std::vector<uint8_t> present_;
};

namespace exact {
// Sign of det[a, b, c] (= orient3d(origin, a, b, c)): +1 when c is to the left of the great
// circle a -> b seen from outside the sphere.
int orient_sphere(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c);
// Sign of det[b - a, c - a, d - a]: +1 when d lies beyond the plane of the counter-clockwise
// triangle (a, b, c), i.e. the triangle is visible from d.
int orient3d(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c, const LatticePoint& d);
}  // namespace exact

}  // namespace lodglobe
