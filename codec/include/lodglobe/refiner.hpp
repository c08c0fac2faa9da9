// The refiner: re-inserts removed vertices one by one, most recent removal first, and runs the
// local synthesis, so that after each insertion it holds the hierarchy's approximation at that
// vertex count; after the last, the input. Depends only on Eigen and the standard library, so the
// browser runs the same code compiled to WebAssembly.
#pragma once
#include <cstdint>
#include <span>
#include <vector>

#include "lodglobe/local_analysis.hpp"
#include "lodglobe/mesh.hpp"
#include "lodglobe/retriangulate.hpp"
#include "lodglobe/stencil.hpp"

namespace lodglobe {

struct Hierarchy;

// Thrown when a record does not fit the current mesh (a corrupt or mismatched stream).
struct RefineError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Refiner {
 public:
  // `capacity`: one more than the largest vertex id that will ever be used.
  Refiner(Domain domain, int k, size_t capacity);

  void add_base(std::span<const uint32_t> ids, std::span<const Vec3> positions,
                std::span<const double> values, std::span<const Triangle> triangles);

  // Reverses one removal: vertex v at p comes back inside the polygon `ring` (CCW), whose current
  // triangles are `coarse` (0-based ring positions); its neighbourhood's values are re-synthesised
  // from the detail coefficient.
  void insert(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
              std::span<const RingTriangle> coarse, double detail);

  size_t vertex_count() const { return alive_count_; }
  size_t triangle_count() const { return faces_.size() - free_faces_.size(); }
  double value(uint32_t v) const { return values_[v]; }
  bool alive(uint32_t v) const { return v < alive_.size() && alive_[v]; }

  // The current mesh, compacted; ids (optional) receives the original id of each vertex.
  ScalarMesh mesh(std::vector<uint32_t>* ids = nullptr) const;

  // Mesh interface for StencilGatherer.
  const Vec3& position(uint32_t v) const { return positions_[v]; }
  template <class F>
  void for_each_neighbour(uint32_t v, F f) const {
    for (uint32_t fi : vfaces_[v])
      for (uint32_t u : faces_[fi])
        if (u != v) f(u);
  }
  template <class F>
  void for_each_face(uint32_t v, F f) const {
    for (uint32_t fi : vfaces_[v]) f(faces_[fi]);
  }

 private:
  uint32_t add_face(const Triangle& t);
  void remove_face(uint32_t f);
  int find_face(const Triangle& t) const;

  Domain domain_;
  int k_;
  size_t alive_count_ = 0;
  std::vector<Vec3> positions_;
  std::vector<double> values_;
  std::vector<uint8_t> alive_;
  std::vector<Triangle> faces_;
  std::vector<uint32_t> free_faces_;
  std::vector<std::vector<uint32_t>> vfaces_;

  StencilGatherer gather_;
  LocalStencil stencil_;
  LocalOperator op_;
  std::vector<uint32_t> ids_;
  std::vector<double> ac_, af_;
};

// A refiner holding the hierarchy's base mesh, ready to take its records.
Refiner base_refiner(const Hierarchy& h);

// Moves `r` (which holds h's base mesh refined so far) forward to `vertices` vertices by reversing
// the next removals; which record comes next follows from r's vertex count. Throws InputError when
// `vertices` is not between r's current count and n.
void refine_forward(Refiner& r, const Hierarchy& h, size_t vertices);

// The hierarchy's approximation with `vertices` vertices (m <= vertices <= n): the base mesh
// refined by the last (vertices - m) removals in reverse order.
ScalarMesh reconstruct(const Hierarchy& h, size_t vertices, std::vector<uint32_t>* ids = nullptr);

// The same vertex set and triangles with the input's own values at the vertices (sub-sampling).
ScalarMesh subsample(const Hierarchy& h, size_t vertices, std::vector<uint32_t>* ids = nullptr);

}  // namespace lodglobe
