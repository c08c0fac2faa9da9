#include "lodglobe/refiner.hpp"

#include <algorithm>
#include <string>

#include "lodglobe/hierarchy.hpp"
#include "lodglobe/huge_pages.hpp"

namespace lodglobe {

Refiner::Refiner(Domain domain, int k, size_t capacity) : domain_(domain), k_(k), capacity_(capacity) {}

// Storage grows with the vertices actually present rather than being sized for n up front: a
// browser that opens a level-8 stream would otherwise wait for ~80 MB of zeroed memory before the
// base mesh, and a server answering a coarse /mesh would touch all of it.
void Refiner::ensure_storage(uint32_t v) {
  if (v < alive_.size()) return;
  const size_t n = std::min(capacity_, std::max<size_t>(size_t(v) + 1, alive_.size() + alive_.size() / 2 + 1024));
  positions_.resize(n);
  values_.resize(n, 0.0);
  alive_.resize(n, 0);
  vfaces_.resize(n);
}

void Refiner::reserve(size_t vertices) {
  vertices = std::min(vertices, capacity_);
  // Huge pages: a stream reserved so is decoded to (about) this size, so its storage is filled.
  reserve_huge_pages(positions_, vertices);
  reserve_huge_pages(values_, vertices);
  reserve_huge_pages(alive_, vertices);
  vfaces_.reserve(vertices);
  // A closed triangulated surface of V vertices has 2V - 4 faces; a planar one fewer.
  reserve_huge_pages(faces_, 2 * vertices);
  reserve_huge_pages(face_alive_, 2 * vertices);
  reserve_huge_pages(across_, 2 * vertices);
}

void Refiner::add_base(std::span<const uint32_t> ids, std::span<const Vec3> positions,
                       std::span<const double> values, std::span<const Triangle> triangles) {
  // (A caller that knows how far it will go reserves first: StreamDecoder::restore, whose snapshot
  // brings every vertex here, where growing by halves cost a tenth of a cold /mesh request.)
  faces_.reserve(faces_.size() + triangles.size());
  face_alive_.reserve(faces_.size() + triangles.size());
  across_.reserve(faces_.size() + triangles.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    const uint32_t v = ids[i];
    if (v >= capacity_) throw RefineError("base vertex id " + std::to_string(v) + " out of range");
    ensure_storage(v);
    if (alive_[v]) throw RefineError("base vertex id " + std::to_string(v) + " repeated");
    positions_[v] = positions[i];
    values_[v] = values[i];
    alive_[v] = 1;
    ++alive_count_;
  }
  for (size_t f = 0; f < triangles.size(); ++f) {
    for (uint32_t v : triangles[f])
      if (v >= alive_.size() || !alive_[v])
        throw RefineError("base triangle " + std::to_string(f) + " names a missing vertex");
    add_face(triangles[f]);
  }
}

uint32_t Refiner::add_face(const Triangle& t) {
  uint32_t f;
  if (!free_faces_.empty()) {
    f = free_faces_.back();
    free_faces_.pop_back();
    faces_[f] = t;
  } else {
    f = uint32_t(faces_.size());
    faces_.push_back(t);
    face_alive_.push_back(0);
    across_.emplace_back();
  }
  face_alive_[f] = 1;
  across_[f] = {kAcrossUnknown, kAcrossUnknown, kAcrossUnknown};
  for (uint32_t v : t) vfaces_.add(v, f);
  return f;
}

void Refiner::remove_face(uint32_t f) {
  for (uint32_t v : faces_[f]) vfaces_.remove(v, f);
  free_faces_.push_back(f);
  face_alive_[f] = 0;
}

uint32_t Refiner::resolve_across(uint32_t f, int e) const {
  const uint32_t a = faces_[f][size_t(e)], b = faces_[f][size_t(e + 1) % 3];
  for (uint32_t g : vfaces_.of(b)) {
    const Triangle& t = faces_[g];
    for (int r = 0; r < 3; ++r)
      if (t[size_t(r)] == b && t[size_t(r + 1) % 3] == a) {
        across_[f][size_t(e)] = g << 2 | uint32_t(r);
        across_[g][size_t(r)] = f << 2 | uint32_t(e);
        return across_[f][size_t(e)];
      }
  }
  across_[f][size_t(e)] = kAcrossNone;
  return kAcrossNone;
}

int Refiner::find_face(const Triangle& t) const {
  for (uint32_t f : vfaces_.of(t[0])) {
    const Triangle& g = faces_[f];
    for (int r = 0; r < 3; ++r)
      if (g[r] == t[0] && g[(r + 1) % 3] == t[1] && g[(r + 2) % 3] == t[2]) return int(f);
  }
  return -1;
}

void Refiner::insert(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                     std::span<const RingTriangle> coarse, double detail) {
  prepare_insert(v, p, ring, coarse);
  finish_insert_detail(detail);
}

void Refiner::prepare_insert(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                             std::span<const RingTriangle> coarse) {
  insert_topology(v, p, ring, coarse, stencil_, ids_);
  if (op_.assemble(stencil_, LocalOperator::Use::synthesis) != AssembleStatus::ok) throw RefineError(degenerate_message(v));
  const int k = stencil_.k;
  ac_.resize(size_t(k));
  for (int i = 1; i <= k; ++i) ac_[i - 1] = values_[ids_[i]];
}

Refiner Refiner::topology_copy() const {
  Refiner c(domain_, k_, capacity_);
  c.reserve(positions_.capacity());  // then the copies below land in reserved storage
  c.positions_ = positions_;
  c.values_.resize(values_.size(), 0.0);  // ensure_storage keeps the arrays the same size
  c.alive_ = alive_;
  c.alive_count_ = alive_count_;
  c.faces_ = faces_;
  c.free_faces_ = free_faces_;
  c.face_alive_ = face_alive_;
  c.vfaces_ = vfaces_;
  c.across_ = across_;
  return c;
}

std::string Refiner::degenerate_message(uint32_t v) {
  return "record for vertex " + std::to_string(v) +
         " gives a degenerate local problem (a folded or flat triangle, or a stencil reaching too far)";
}

void Refiner::insert_topology(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                              std::span<const RingTriangle> coarse, LocalStencil& stencil, std::vector<uint32_t>& ids) {
  insert_topology(v, p, ring, coarse);
  if (!gather_.gather(*this, domain_, v, ring, coarse, k_, stencil, ids)) throw RefineError(degenerate_message(v));
}

void Refiner::insert_topology(uint32_t v, const Vec3& p, std::span<const uint32_t> ring,
                              std::span<const RingTriangle> coarse) {
  const size_t l = ring.size();
  if (v >= capacity_) throw RefineError("record vertex id " + std::to_string(v) + " out of range");
  ensure_storage(v);
  if (alive_[v]) throw RefineError("record re-inserts vertex " + std::to_string(v) + " which is present");
  if (l < 3 || l > kMaxRingSize || coarse.size() != l - 2)
    throw RefineError("record for vertex " + std::to_string(v) + " has a ring of " + std::to_string(l) +
                      " and " + std::to_string(coarse.size()) + " coarse triangles");
  for (uint32_t u : ring)
    if (u >= alive_.size() || !alive_[u])
      throw RefineError("record for vertex " + std::to_string(v) + " names missing vertex " + std::to_string(u));
  // Find every coarse triangle before changing anything, so that a bad record leaves the mesh as
  // it was.
  std::array<uint32_t, kMaxRingSize> slots;
  for (size_t c = 0; c < coarse.size(); ++c) {
    const RingTriangle& t = coarse[c];
    if (t[0] >= l || t[1] >= l || t[2] >= l)
      throw RefineError("record for vertex " + std::to_string(v) + " has a coarse triangle outside its ring");
    const int f = find_face(Triangle{ring[t[0]], ring[t[1]], ring[t[2]]});
    if (f < 0) throw RefineError("record for vertex " + std::to_string(v) + " names a triangle that is not in the mesh");
    for (size_t d = 0; d < c; ++d)
      if (slots[d] == uint32_t(f)) throw RefineError("record for vertex " + std::to_string(v) + " names a triangle twice");
    slots[c] = uint32_t(f);
  }
  // The face outside each ring edge ring[i] -> ring[i+1], from the one coarse triangle holding that
  // edge: the fan's faces are joined to these. A ring edge in no coarse triangle, or with a coarse
  // triangle on both sides, means the triangles are not a triangulation of the ring's polygon.
  std::array<uint32_t, kMaxRingSize> outside;
  outside.fill(kAcrossUnknown);
  for (size_t c = 0; c < coarse.size(); ++c)
    for (int e = 0; e < 3; ++e) {
      const size_t i = coarse[c][size_t(e)];
      if (coarse[c][size_t(e + 1) % 3] != (i + 1) % l) continue;
      // The face slot holds the triangle in some rotation: find the edge that starts at ring[i].
      int fe = 0;
      while (faces_[slots[c]][size_t(fe)] != ring[i]) ++fe;
      const uint32_t g = packed_across(slots[c], fe);
      if (outside[i] != kAcrossUnknown ||
          (g != kAcrossNone && std::find(slots.begin(), slots.begin() + coarse.size(), g >> 2) != slots.begin() + coarse.size()))
        throw RefineError("record for vertex " + std::to_string(v) + " has coarse triangles that do not tile its ring");
      outside[i] = g;
    }
  for (size_t i = 0; i < l; ++i)
    if (outside[i] == kAcrossUnknown)
      throw RefineError("record for vertex " + std::to_string(v) + " has coarse triangles that do not tile its ring");
  // Take out the coarse triangles of the polygon of influence; put in the fan of v.
  for (size_t c = 0; c < coarse.size(); ++c) remove_face(slots[c]);
  positions_[v] = p;
  alive_[v] = 1;
  ++alive_count_;
  std::array<uint32_t, kMaxRingSize> fan;
  for (size_t i = 0; i < l; ++i) fan[i] = add_face(Triangle{v, ring[i], ring[(i + 1) % l]});
  // Fan face i is (v, ring[i], ring[i+1]): edge 0 is shared with fan face i-1's edge 2, edge 1
  // with the outside face.
  for (size_t i = 0; i < l; ++i) {
    const uint32_t f = fan[i];
    across_[f][0] = fan[(i + l - 1) % l] << 2 | 2;
    across_[f][2] = fan[(i + 1) % l] << 2 | 0;
    across_[f][1] = outside[i];
    if (outside[i] != kAcrossNone) across_[outside[i] >> 2][outside[i] & 3] = f << 2 | 1;
  }
}

void Refiner::finish_insert_detail(double detail) {
  const int k = stencil_.k;
  af_.resize(size_t(k) + 1);
  op_.synthesise(ac_.data(), detail, af_.data());
  for (int i = 0; i <= k; ++i) values_[ids_[i]] = af_[i];
}

void Refiner::finish_insert_value(double value_delta) {
  const int k = stencil_.k;
  af_.resize(size_t(k) + 1);
  op_.synthesise_value(ac_.data(), value_delta, af_.data());
  for (int i = 0; i <= k; ++i) values_[ids_[i]] = af_[i];
}

ScalarMesh Refiner::mesh(std::vector<uint32_t>* ids) const {
  ScalarMesh out;
  out.domain = domain_;
  // Every array below is filled to its reserved size: huge pages where the kernel offers them.
  std::vector<uint32_t> index, local_ids;
  reserve_huge_pages(index, alive_.size());
  index.assign(alive_.size(), UINT32_MAX);
  reserve_huge_pages(out.positions, alive_count_);
  reserve_huge_pages(out.values, alive_count_);
  reserve_huge_pages(out.triangles, triangle_count());
  reserve_huge_pages(local_ids, alive_count_);
  for (uint32_t v = 0; v < alive_.size(); ++v)
    if (alive_[v]) {
      index[v] = uint32_t(out.positions.size());
      out.positions.push_back(positions_[v]);
      out.values.push_back(values_[v]);
      local_ids.push_back(v);
    }
  for (size_t f = 0; f < faces_.size(); ++f)
    if (face_alive_[f]) out.triangles.push_back(Triangle{index[faces_[f][0]], index[faces_[f][1]], index[faces_[f][2]]});
  if (ids) *ids = std::move(local_ids);
  return out;
}

Refiner base_refiner(const Hierarchy& h) {
  Refiner r(h.domain, h.k, h.n());
  std::vector<Vec3> base_pos;
  for (uint32_t v : h.base_vertices) base_pos.push_back(h.positions[v]);
  r.add_base(h.base_vertices, base_pos, h.base_values, h.base_triangles);
  return r;
}

void refine_forward(Refiner& r, const Hierarchy& h, size_t vertices) {
  if (vertices < r.vertex_count() || vertices > h.n())
    throw InputError("vertex count " + std::to_string(vertices) + " is outside the range [" +
                     std::to_string(r.vertex_count()) + ", " + std::to_string(h.n()) + "] reachable from here");
  while (r.vertex_count() < vertices) {
    // Records go back from the last removal: the k-th insertion reverses removal n - m - k.
    const size_t rec = h.removal_count() - 1 - (r.vertex_count() - h.m());
    const uint32_t v = h.removed[rec];
    r.insert(v, h.positions[v], h.ring_of(rec), h.coarse_of(rec), h.detail[rec]);
  }
}

namespace {
Refiner refine_to(const Hierarchy& h, size_t vertices) {
  if (vertices < h.m() || vertices > h.n())
    throw InputError("vertex count " + std::to_string(vertices) + " is outside the hierarchy's range [" +
                     std::to_string(h.m()) + ", " + std::to_string(h.n()) + "]");
  Refiner r = base_refiner(h);
  refine_forward(r, h, vertices);
  return r;
}
}  // namespace

ScalarMesh reconstruct(const Hierarchy& h, size_t vertices, std::vector<uint32_t>* ids) {
  ScalarMesh out = refine_to(h, vertices).mesh(ids);
  out.radius = h.radius;
  return out;
}

ScalarMesh subsample(const Hierarchy& h, size_t vertices, std::vector<uint32_t>* ids) {
  std::vector<uint32_t> local;
  ScalarMesh out = reconstruct(h, vertices, &local);
  for (size_t i = 0; i < local.size(); ++i) out.values[i] = h.original_values[local[i]];
  if (ids) *ids = std::move(local);
  return out;
}

}  // namespace lodglobe
