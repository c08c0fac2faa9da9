// Point location on a lattice stream's mesh (FORMAT.md, "Records on a lattice"): which current
// triangle a lattice point falls in, and which triangles a point coming back there would replace
// if the mesh is the convex hull of its points (the Bowyer-Watson cavity on the sphere).
//
// Every answer depends only on the current mesh (its triangles and face slots), never on the
// history that made it, so a decoder restored from a snapshot at a chunk boundary answers exactly
// as one that decoded every record before it: a point on an edge belongs to the face that holds
// that edge from its lower vertex id to its higher, and walks start from canonical places.
#pragma once
#include <algorithm>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "lodglobe/refiner.hpp"
#include "lodglobe/sphere_lattice.hpp"

namespace lodglobe {

class LatticeLocator {
 public:
  // capacity: one more than the largest stream vertex id.
  LatticeLocator(std::shared_ptr<const LatticePoints> points, size_t capacity);

  const LatticePoints& points() const { return *points_; }
  const LatticePresence& presence() const { return presence_; }
  // Stream vertex v (present in the refiner) is lattice point `id`. Vertices are added in
  // increasing v. Throws InputError when id is out of range or already present.
  void add_vertex(uint32_t v, uint32_t id);
  // Stream vertices 0..ids.size()-1 are lattice points ids[v]; the locator must be empty. The same
  // state as add_vertex one by one, in time linear in the lattice (a decoder restored from a
  // snapshot). Throws InputError naming a vertex when an id is out of range or repeated.
  void add_all(std::span<const uint32_t> ids);
  uint32_t lattice_of(uint32_t v) const { return lattice_of_[v]; }

  // The face slot of r holding lattice point x (closed triangle, the tie rule above), or -1 when
  // no face holds it (a mesh that is not a triangulation of the sphere).
  int locate(const Refiner& r, uint32_t x) const;
  // The faces in conflict with x, connected to f0 through such faces (f0 itself always): the
  // Bowyer-Watson cavity. False when they are more than max_faces. Two notions of conflict:
  //  - hull: x lies strictly beyond the face's plane (exact). The builder's re-triangulations are
  //    convex-hull swaps on the grid points, so this is right for the triangles it made;
  //  - sphere: x lies inside the face's circumcircle on the sphere of directions. Snapping moves
  //    points off the sphere by up to half a grid step (1.5e-5 at 16 bits), more than the sphere
  //    bulges over a level-8 edge (7e-6), so the input icosphere's own triangles are often not
  //    the hull of their snapped points, but they are always Delaunay on the sphere.
  enum class CavityKind { hull, sphere };
  bool cavity(const Refiner& r, CavityKind kind, uint32_t x, uint32_t f0, size_t max_faces,
              std::vector<uint32_t>& out) const;
  // Both conflict tests of face f with lattice point x: 2 * hull + sphere.
  int conflicts(const Refiner& r, uint32_t f, uint32_t x) const;
  // x (a unit vector) inside the circumcircle of face f on the sphere of directions.
  bool in_circumcircle(const Refiner& r, uint32_t f, const Vec3& x) const;
  // Lattice point id as a unit vector.
  Vec3 direction(uint32_t id) const;

  // The rings of lattice points around `from` at icosphere-graph distance 1, 2, ... kNearRings,
  // in a canonical breadth-first order: f(absent points of ring d, d) for each ring in turn until
  // it returns true. Records name a point near the previous record's by ring and index (the
  // greedy order is local: a third of ETOPO5's records fall next to the previous one).
  static constexpr int kNearRings = 16;
  template <class F>
  void for_each_ring(uint32_t from, F f) const {
    if (++epoch_ == 0) {
      std::fill(seen_.begin(), seen_.end(), 0);
      epoch_ = 1;
    }
    if (from >= seen_.size()) return;
    // Everything the loop touches is in locals: seen_ holds bytes, and a byte store may alias any
    // object, so through the members the compiler reloaded the vectors' pointers (and next_'s end
    // and capacity for push_back) after every mark. Each point has at most 6 neighbours, so a ring
    // has at most 6 times the points of the one before: the buffers are sized for that first.
    uint8_t* const seen = seen_.data();
    const uint8_t epoch = epoch_;
    const std::span<const std::array<uint32_t, 6>> neighbours = points_->all_neighbours();
    const std::span<const uint8_t> present = presence_.present_flags();
    if (frontier_.empty()) frontier_.resize(1);
    frontier_[0] = from;
    size_t count = 1;
    seen[from] = epoch;
    for (int d = 1; d <= kNearRings; ++d) {
      if (next_.size() < 6 * count) next_.resize(6 * count);
      if (absent_.size() < 6 * count) absent_.resize(6 * count);
      uint32_t* const next = next_.data();
      uint32_t* const absent = absent_.data();
      const uint32_t* const frontier = frontier_.data();
      size_t n_next = 0, n_absent = 0;
      for (size_t i = 0; i < count; ++i)
        for (uint32_t w : neighbours[frontier[i]]) {
          if (w == UINT32_MAX || seen[w] == epoch) continue;
          seen[w] = epoch;
          // Its neighbours are read in the next ring: their row of the 16 MB (level 8) table is
          // fetched now, while this ring is walked.
          __builtin_prefetch(&neighbours[w]);
          next[n_next++] = w;
          if (!present[w]) absent[n_absent++] = w;
        }
      if (f(std::span<const uint32_t>(absent, n_absent), d)) return;
      frontier_.swap(next_);
      count = n_next;
    }
  }

 private:
  const LatticePoint& at(uint32_t v) const { return points_->point(lattice_of_[v]); }
  bool contains(const Refiner& r, uint32_t f, const LatticePoint& x) const;
  int apply_tie_rule(const Refiner& r, uint32_t f, const LatticePoint& x) const;
  // A present vertex near x: the lowest stream id in the finest non-empty cube-map cell around x.
  uint32_t nearby_vertex(const LatticePoint& x) const;
  // The cube-map cell of x at the finest level; the cell at a coarser level j is the finest one's
  // coordinates shifted (a floor of a floor): cell_at(c, j) is its index in cells_[j].
  struct CubeCell {
    size_t face, u, w;
  };
  CubeCell finest_cell(const LatticePoint& x) const;
  // v (just given its lattice point) in every cube-map cell around it that has no vertex yet.
  void mark_cells(uint32_t v);
  size_t cell_at(const CubeCell& c, int level) const;

  std::shared_ptr<const LatticePoints> points_;
  LatticePresence presence_;
  std::vector<uint32_t> lattice_of_;
  std::vector<std::vector<uint32_t>> cells_;  // per level j: 6 * 4^j cube-map cells
  // Breadth-first scratch: seen_[id] == epoch_ marks a point reached in the current walk.
  // One byte per point (655 KB at level 8, not 2.6 MB: the walk's look-ups miss the cache less),
  // so the marks are wiped every 255 walks.
  mutable std::vector<uint8_t> seen_;
  mutable std::vector<uint32_t> frontier_, next_, absent_;
  mutable uint8_t epoch_ = 0;
};

}  // namespace lodglobe
