// The refiner: re-inserts removed vertices one by one, most recent removal first, and runs the
// local synthesis, so that after each insertion it holds the hierarchy's approximation at that
// vertex count; after the last, the input. Depends only on Eigen and the standard library, so the
// browser runs the same code compiled to WebAssembly.
#pragma once
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "lodglobe/local_analysis.hpp"
#include "lodglobe/mesh.hpp"
#include "lodglobe/retriangulate.hpp"
#include "lodglobe/stencil.hpp"
#include "lodglobe/vertex_faces.hpp"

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

  // The same in two steps, for the stream codec: prepare_insert changes the topology and sets up
  // the local problem (stencil_ids(), local_operator(), coarse_values()); a finish_* call then
  // synthesises the values, from b or from the change of the new vertex's value
  // (LocalOperator::synthesise_value). Throws RefineError when the record does not fit the mesh
  // or would fold it (a fan triangle of non-positive area in the analysis plane).
  void prepare_insert(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                      std::span<const RingTriangle> coarse);
  void finish_insert_detail(double detail);
  void finish_insert_value(double value_delta);
  // prepare_insert's first half, for a decoder that synthesises elsewhere (StreamDecoder's
  // pipeline): checks the record and changes the topology as prepare_insert does, and gathers the
  // local problem into `stencil` and `ids` (StencilGatherer::gather) instead of assembling it. The
  // values are not touched.
  void insert_topology(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                       std::span<const RingTriangle> coarse, LocalStencil& stencil, std::vector<uint32_t>& ids);
  // The topology alone (no stencil), for a decoder whose pipeline gathers on a copy of this mesh.
  void insert_topology(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                       std::span<const RingTriangle> coarse);
  // After v's insertion: how many local vertices besides v its stencil has (its K-ring).
  int local_count(uint32_t v, std::span<const uint32_t> ring) { return gather_.local_count(*this, v, ring, k_); }
  // A refiner with this one's mesh (positions, faces, adjacency) and room for as many vertices,
  // but no values: what StreamDecoder's pipeline gathers on.
  Refiner topology_copy() const;
  // The message of a record whose local problem is degenerate (prepare_insert's RefineError).
  static std::string degenerate_message(uint32_t v);
  // The values by vertex id, for a synthesis running beside this refiner (StreamDecoder's pipeline
  // writes the values of a record's stencil while the next records change the topology). Stays
  // valid while the storage does not move: after reserve(n) for every vertex that will be added.
  double* value_storage() { return values_.data(); }
  size_t value_storage_capacity() const { return values_.capacity(); }
  std::span<const uint32_t> stencil_ids() const { return {ids_.data(), size_t(stencil_.k) + 1}; }
  const LocalOperator& local_operator() const { return op_; }
  // The current values of stencil vertices 1..k (the coarse coefficients of the prepared problem).
  const std::vector<double>& coarse_values() const { return ac_; }

  // Face slots: faces live in slots 0..face_slots()-1, some of them free (reused first).
  size_t face_slots() const { return faces_.size(); }
  bool face_alive(uint32_t f) const { return f < face_alive_.size() && face_alive_[f]; }
  const Triangle& face(uint32_t f) const { return faces_[f]; }
  // The slot holding the triangle (a, b, c) in this rotation or another, or -1.
  int find_face(const Triangle& t) const;
  // The face slots around a present vertex (in no particular order).
  std::span<const uint32_t> faces_of(uint32_t v) const { return vfaces_.of(v); }
  // The face on the other side of edge e (corners e, e+1) of face f, or -1 on a boundary.
  int face_across(uint32_t f, int e) const { return across(f, e).face; }
  // The same with the edge's index in that face (its corners e+1, e of f in that order).
  struct Across {
    int face;  // -1 on a boundary
    int edge;
  };
  Across across(uint32_t f, int e) const {
    const uint32_t a = packed_across(f, e);
    return a == kAcrossNone ? Across{-1, -1} : Across{int(a >> 2), int(a & 3)};
  }
  void set_value(uint32_t v, double x) { values_[v] = x; }  // v must be present
  size_t capacity() const { return capacity_; }
  // Address space for `vertices` vertices (at most the capacity) and the faces of a closed mesh
  // of that many, allocated at once but not touched: storage then grows into it as vertices
  // arrive, without the copies of growing by halves (the pages are touched, and faulted in, only
  // when used, so a coarse mesh costs no more memory than before). StreamDecoder reserves the
  // whole stream when it restores a snapshot, else at its first chunk: not before the base, which
  // a browser draws first (in WebAssembly the memory growth cost the base 5-12 ms).
  void reserve(size_t vertices);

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
    for (uint32_t fi : vfaces_.of(v))
      for (uint32_t u : faces_[fi])
        if (u != v) f(u);
  }
  void prefetch(uint32_t v) const {
    vfaces_.prefetch(v);
    __builtin_prefetch(&positions_[v]);
  }
  // The triangles around v are wanted soon (v's face list is in cache by then).
  void prefetch_faces(uint32_t v) const {
    for (uint32_t fi : vfaces_.of(v)) __builtin_prefetch(&faces_[fi]);
  }
  template <class F>
  void for_each_face(uint32_t v, F f) const {
    for (uint32_t fi : vfaces_.of(v)) f(faces_[fi]);
  }

 private:
  uint32_t add_face(const Triangle& t);
  // across_[f][e], found first if unknown.
  uint32_t packed_across(uint32_t f, int e) const {
    const uint32_t a = across_[f][size_t(e)];
    return a == kAcrossUnknown ? resolve_across(f, e) : a;
  }
  // Finds the face across edge e of f in b's face list and remembers it on both sides.
  uint32_t resolve_across(uint32_t f, int e) const;
  void ensure_storage(uint32_t v);
  void remove_face(uint32_t f);

  Domain domain_;
  int k_;
  size_t capacity_;
  size_t alive_count_ = 0;
  std::vector<Vec3> positions_;
  std::vector<double> values_;
  std::vector<uint8_t> alive_;
  std::vector<Triangle> faces_;
  std::vector<uint32_t> free_faces_;
  std::vector<uint8_t> face_alive_;
  VertexFaces vfaces_;
  // The face across each edge of each slot, as (face << 2 | its edge), kAcrossNone on a boundary,
  // or kAcrossUnknown until first asked (a mesh restored from a snapshot starts so: working out
  // its 4 M half-edges up front would add a third to a cold /mesh request). An insertion sets its
  // fan's entries and those of the faces around it, so each is found by a search at most once
  // instead of at every step of every walk (a tenth of decoding).
  static constexpr uint32_t kAcrossNone = UINT32_MAX, kAcrossUnknown = UINT32_MAX - 1;
  mutable std::vector<std::array<uint32_t, 3>> across_;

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
