// Gathering the local problem of one vertex removal from a mesh: the K-ring numbering, the outer
// triangles and the analysis-plane coordinates. A template over the mesh so that the builder
// (OpenMesh) and the refiner (its own light mesh) run the very same code and therefore hand
// LocalOperator identical input — the condition for exact reconstruction.
//
// A Mesh provides:
//   const Vec3& position(uint32_t v) const;
//   template <class F> void for_each_neighbour(uint32_t v, F f) const;   // f(uint32_t), any order
//   template <class F> void for_each_face(uint32_t v, F f) const;        // f(const Triangle&), CCW
// and optionally
//   void prefetch(uint32_t v) const;   // v's adjacency and position are wanted soon
// (the refiner's mesh is scattered over memory in the greedy order, and the gathering is bound by
// memory latency: asking for a whole ring at once overlaps the misses).
#pragma once
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "lodglobe/local_analysis.hpp"
#include "lodglobe/mesh.hpp"

namespace lodglobe {

// The analysis plane. Plane data: the (x, y) plane itself, translated to M. Sphere data: the
// gnomonic projection onto the plane tangent at M, p -> p / <p, m> (central projection), in which
// every chord triangle with corners on the sphere is a straight-sided triangle; the hats are taken
// linear in these coordinates and the planar measure is used (codec/README.md says why).
struct AnalysisFrame {
  Domain domain = Domain::sphere;
  Vec3 centre{0, 0, 1}, e1{1, 0, 0}, e2{0, 1, 0};

  // Points farther than ~78 degrees from M are refused: the gnomonic map degenerates toward the
  // horizon. Only stencils spanning a large part of a very coarse mesh ever reach it.
  static constexpr double kMinCosine = 0.2;

  AnalysisFrame(Domain d, const Vec3& m) : domain(d), centre(m) {
    if (d == Domain::sphere) {
      // Tangent basis from the coordinate axis least aligned with m; (e1, e2, m) right-handed so
      // that counter-clockwise seen from outside stays counter-clockwise in the plane.
      const double ax = std::abs(m[0]), ay = std::abs(m[1]), az = std::abs(m[2]);
      Vec3 axis = (ax <= ay && ax <= az) ? Vec3{1, 0, 0} : (ay <= az ? Vec3{0, 1, 0} : Vec3{0, 0, 1});
      Vec3 t = cross(axis, m);
      const double n = std::sqrt(dot(t, t));
      e1 = Vec3{t[0] / n, t[1] / n, t[2] / n};
      e2 = cross(m, e1);
    }
  }
  bool visible(const Vec3& p) const {
    return domain == Domain::plane || dot(p, centre) >= kMinCosine * std::sqrt(dot(p, p));
  }
  Vec2 project(const Vec3& p) const {
    if (domain == Domain::plane) return Vec2{p[0] - centre[0], p[1] - centre[1]};
    const double s = 1.0 / dot(p, centre);
    return Vec2{dot(p, e1) * s, dot(p, e2) * s};
  }
  static double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  static Vec3 cross(const Vec3& a, const Vec3& b) {
    return Vec3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  }
};

// Vertex id -> local index for the few dozen vertices of one stencil: an open-addressing table
// that stays in L1, cleared after each stencil through the list of slots it used, instead of an
// array of 4 bytes per mesh vertex (2.6 MB per gatherer at level 8, in the browser's memory too).
// Decoding speed measured the same either way (level 8, alternating runs: 13.3-17.4 s for both on
// this VM). Grows when a stencil is larger than expected (large K).
class LocalIndex {
 public:
  static constexpr int kAbsent = -1;
  LocalIndex() { rehash(1024); }
  int get(uint32_t v) const {
    for (uint32_t s = slot0(v);; s = (s + 1) & mask_) {
      const Slot e = slots_[s];
      if (e.key == v) return e.value;
      if (e.key == kNoKey) return kAbsent;
    }
  }
  void set(uint32_t v, int value) {
    if (2 * (used_.size() + 1) > slots_.size()) rehash(2 * slots_.size());
    uint32_t s = slot0(v);
    while (slots_[s].key != kNoKey && slots_[s].key != v) s = (s + 1) & mask_;
    if (slots_[s].key == kNoKey) {
      slots_[s].key = v;
      used_.push_back(s);
    }
    slots_[s].value = value;
  }
  void clear() {
    for (uint32_t s : used_) slots_[s].key = kNoKey;
    used_.clear();
  }

 private:
  static constexpr uint32_t kNoKey = UINT32_MAX;
  uint32_t slot0(uint32_t v) const { return (v * 0x9E3779B1u) >> shift_; }
  void rehash(size_t size) {
    std::vector<Slot> old;
    for (uint32_t s : used_) old.push_back(slots_[s]);
    slots_.assign(size, Slot{});
    used_.clear();
    mask_ = uint32_t(size - 1);
    shift_ = 32 - std::countr_zero(uint32_t(size));
    for (const Slot& e : old) set(e.key, e.value);
  }
  // Key and value side by side: a probe reads one 8-byte slot.
  struct Slot {
    uint32_t key = kNoKey;
    int value = kAbsent;
  };
  std::vector<Slot> slots_;
  std::vector<uint32_t> used_;
  uint32_t mask_ = 0;
  int shift_ = 32;
};

// The analysis-plane coordinates of a gathered stencil: st.xy[i] from the position of ids[i]
// (`position(id)`), in the frame at ids[0] = M. False when a point is not visible in that frame.
template <class PositionOf>
bool project_stencil(Domain domain, PositionOf position, std::span<const uint32_t> ids, LocalStencil& st) {
  const AnalysisFrame frame(domain, position(ids[0]));
  st.xy.resize(ids.size());
  bool ok = true;
  for (size_t i = 0; i < ids.size(); ++i) {
    const Vec3& p = position(ids[i]);
    if (!frame.visible(p)) ok = false;
    st.xy[i] = frame.project(p);
  }
  return ok;
}

// Reusable scratch space (no allocation per removal once warmed up).
class StencilGatherer {
 public:
  // Fills `st` and `ids` (ids[i] = mesh vertex of local index i; extra vertices follow the local
  // ones) for the removal of `m` whose CCW ring is `ring`, re-triangulated by `coarse` (triples of
  // 0-based ring positions). The mesh must currently be T_f (m present with its fan).
  // Returns false when a needed vertex is not visible in the analysis frame.
  template <class Mesh>
  bool gather(const Mesh& mesh, Domain domain, uint32_t m, std::span<const uint32_t> ring,
              std::span<const std::array<uint8_t, 3>> coarse, int K, LocalStencil& st,
              std::vector<uint32_t>& ids) {
    constexpr int kExtra = -3;  // a corner of an outer triangle only (LocalIndex mark)
    LocalIndex& local = local_;
    const int k = collect_rings(mesh, m, ring, K, ids);

    // Outer triangles: every face around a local vertex (other than M) not incident to M, taken once
    // (from its lowest local corner), rotated to start at its smallest vertex id; in the order of
    // that corner, and the few taken from one corner sorted, so the summation order is canonical
    // too (one sort of all ~76 faces of a K = 2 stencil was 5 % of decoding).
    faces_.clear();
    extra_.clear();
    // The triangles of local vertex i + kFaceLookahead are fetched while vertex i's are read.
    constexpr int kFaceLookahead = 3;
    auto prefetch_faces = [&](int i) {
      if constexpr (requires { mesh.prefetch_faces(m); })
        if (i <= k) mesh.prefetch_faces(ids[i]);
    };
    for (int i = 1; i <= kFaceLookahead; ++i) prefetch_faces(i);
    for (int i = 1; i <= k; ++i) {
      prefetch_faces(i + kFaceLookahead);
      const uint32_t vi = ids[i];
      const size_t group = faces_.size();
      mesh.for_each_face(vi, [&](const Triangle& t) {
        // Taken from vertex i when no other corner has a lower local index (nor is M): stop at the
        // first that has; i's own corner needs no look-up.
        int li[3];
        for (int c = 0; c < 3; ++c) {
          if (t[c] == vi) {
            li[c] = i;
            continue;
          }
          if (t[c] == m) return;
          li[c] = local.get(t[c]);
          if (li[c] >= 0 && li[c] < i) return;
        }
        int r = 0;
        if (t[1] < t[r]) r = 1;
        if (t[2] < t[r]) r = 2;
        faces_.push_back(OuterFace{{t[r], t[(r + 1) % 3], t[(r + 2) % 3]}, {li[r], li[(r + 1) % 3], li[(r + 2) % 3]}});
      });
      // Insertion sort of this corner's faces (at most its valence, mostly 2-4).
      for (size_t a = group + 1; a < faces_.size(); ++a)
        for (size_t b = a; b > group && faces_[b].key() < faces_[b - 1].key(); --b) std::swap(faces_[b], faces_[b - 1]);
    }
    for (const OuterFace& f : faces_)
      for (int c = 0; c < 3; ++c)
        if (f.local[c] < 0 && local.get(f.t[c]) == LocalIndex::kAbsent) {
          if constexpr (requires { mesh.prefetch(m); }) mesh.prefetch(f.t[c]);  // its position, below
          local.set(f.t[c], kExtra);
          extra_.push_back(f.t[c]);
        }
    std::sort(extra_.begin(), extra_.end());
    for (uint32_t v : extra_) {
      local.set(v, int(ids.size()));
      ids.push_back(v);
    }

    st.l = int(ring.size());
    st.k = k;
    const bool ok = project_stencil(domain, [&](uint32_t v) -> const Vec3& { return mesh.position(v); }, ids, st);
    st.outer.resize(faces_.size());
    for (size_t f = 0; f < faces_.size(); ++f) {
      const OuterFace& o = faces_[f];
      for (int c = 0; c < 3; ++c) st.outer[f][c] = o.local[c] >= 0 ? o.local[c] : local.get(o.t[c]);
    }
    st.coarse.resize(coarse.size());
    for (size_t f = 0; f < coarse.size(); ++f)
      for (int c = 0; c < 3; ++c) st.coarse[f][c] = int(coarse[f][c]) + 1;
    return ok;
  }

  // The number k of local vertices other than M that gather() would number: the ring at K = 1,
  // rings 2..K found on the mesh otherwise (what a decoder needs to read a record's corrections
  // without gathering its stencil).
  template <class Mesh>
  int local_count(const Mesh& mesh, uint32_t m, std::span<const uint32_t> ring, int K) {
    if (K <= 1) return int(ring.size());
    return collect_rings(mesh, m, ring, K, scratch_ids_);
  }

 private:
  // M, its ring, then rings 2..K into `ids` and the local index; returns k (ids.size() - 1).
  template <class Mesh>
  int collect_rings(const Mesh& mesh, uint32_t m, std::span<const uint32_t> ring, int K, std::vector<uint32_t>& ids) {
    constexpr int kProvisional = -2;  // a vertex of the ring being gathered (LocalIndex mark)
    LocalIndex& local = local_;
    local.clear();
    ids.clear();
    if constexpr (requires { mesh.prefetch(m); })
      for (uint32_t v : ring) mesh.prefetch(v);
    local.set(m, 0);
    ids.push_back(m);
    for (uint32_t v : ring) {
      local.set(v, int(ids.size()));
      ids.push_back(v);
    }
    // Rings 2..K in breadth-first order, each ring sorted by vertex id (a canonical numbering that
    // does not depend on how a mesh stores its adjacency).
    size_t ring_begin = 1, ring_end = ids.size();
    for (int depth = 2; depth <= K; ++depth) {
      next_.clear();
      for (size_t i = ring_begin; i < ring_end; ++i) {
        mesh.for_each_neighbour(ids[i], [&](uint32_t u) {
          if (local.get(u) == LocalIndex::kAbsent) {
            if constexpr (requires { mesh.prefetch(u); }) mesh.prefetch(u);
            local.set(u, kProvisional);  // de-duplicates
            next_.push_back(u);
          }
        });
      }
      std::sort(next_.begin(), next_.end());
      for (uint32_t u : next_) {
        local.set(u, int(ids.size()));
        ids.push_back(u);
      }
      ring_begin = ring_end;
      ring_end = ids.size();
      if (next_.empty()) break;
    }
    return int(ids.size()) - 1;
  }

  struct OuterFace {
    Triangle t;    // rotated to start at its smallest vertex id
    int local[3];  // local indices of its corners (< 0: an extra vertex, numbered later)
    // The order of t: its first two corners (a directed edge belongs to one face of a manifold
    // mesh, so they decide), as one integer — cheaper to compare than the array.
    uint64_t key() const { return uint64_t(t[0]) << 32 | t[1]; }
  };
  LocalIndex local_;
  std::vector<uint32_t> next_, extra_, scratch_ids_;
  std::vector<OuterFace> faces_;
};

}  // namespace lodglobe
