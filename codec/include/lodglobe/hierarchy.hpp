// The multiresolution hierarchy: the ordered vertex removals of the greedy builder, each with the
// data its reversal needs (the vertex, its polygon of influence, the coarse triangles that filled
// it, the detail coefficient), and the base mesh that remains.
#pragma once
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "lodglobe/mesh.hpp"
#include "lodglobe/retriangulate.hpp"

namespace lodglobe {

enum class CostKind : uint8_t {
  paper = 0,   // formula (1): distance-weighted neighbour average against the vertex value
  detail = 1,  // |b|, the detail coefficient the removal would produce
  l2 = 2,      // ||F^f - F^c||, the exact L2 error of the removal
};
const char* to_string(CostKind c);
CostKind parse_cost(const std::string& s);  // throws InputError

enum class LockMode : uint8_t {
  strict = 0,  // locked vertices are never removed (the paper)
  tiered = 1,  // locked vertices are removed only after every unlocked one
};
const char* to_string(LockMode m);
LockMode parse_lock_mode(const std::string& s);

// When the costs of the full-analysis kinds (detail, l2) are recomputed after a removal
// (codec/README.md, "Refreshing costs"). The paper's cost is cheap and always eager.
enum class CostRefresh : uint8_t {
  eager = 0,  // every cost whose inputs changed, at once: the exact greedy order
  lazy = 1,   // at once the vertices whose own coefficient changed; the rest of the stencils
              // that saw a change are marked stale and recomputed when they reach the top
};
const char* to_string(CostRefresh r);
CostRefresh parse_cost_refresh(const std::string& s);

struct BuildOptions {
  int k = 2;                          // localization: K-ring of the local problem
  CostKind cost = CostKind::paper;
  CostRefresh refresh = CostRefresh::eager;
  std::vector<double> keep_isovalues;  // lock vertices whose closed 1-ring crosses one of these
  LockMode lock_mode = LockMode::strict;
  // Feature locks hold while the mesh has more than this many vertices; from there on every vertex
  // competes by cost (0: they hold to the end). With tiered locks, every mesh above the count
  // keeps the whole feature set, and the coarse meshes below it are not made of feature vertices
  // alone (codec/README.md, "Feature locks").
  size_t unlock_below = 0;
  // The same count given as a multiple of the feature-locked vertices (0: not used; with both, the
  // larger holds): 2 keeps the features whole down to twice their own count, at any level.
  double unlock_below_factor = 0;
  size_t base_vertices = 0;           // stop at this many vertices (0: as few as allowed)
  // Removal order among near-equal costs. 0: exact cost order (the paper's). B > 0: costs are
  // compared in bins of 2^(1/B) (a factor 2 at B = 1, 1.19 at B = 4), and within a bin vertices go
  // in a fixed spatial order (a Morton curve over the cube map on the sphere, over the bounding
  // square on the plane), so that consecutive removals, and hence consecutive stream records, lie
  // close together and the stream names them in fewer bits. ETOPO5 level 8 (20-bit positions),
  // against exact order: B = 4 stream 11 % smaller, relative L2 error at equal vertex count within
  // +2.4 % (mean -0.2 %); B = 2: 14 %, +5.7 % (mean +0.4 %); B = 1: 17 %, +13 % (mean +3.9 %). At
  // equal bytes received, what a streaming viewer sees, every B tried had the lower error (B = 1:
  // 0.68-0.99 of exact order's). `lodglobe build` uses B = 1 (codec/README.md).
  int order_bins = 0;
  // Run the synthesis after every analysis and record the worst round-trip error (diagnostic;
  // doubles the cost of a removal).
  bool verify_roundtrip = false;
  // Numerical stability: a removal whose synthesis would amplify coarse-coefficient errors by more
  // than this (LocalOperator::synthesis_gain) waits. 0 disables the guard.
  double max_synthesis_gain = 8;
  // Threads for the cost refreshes of the detail and l2 costs (0: every core; the paper's cost always
  // runs on one). The hierarchy does not depend on it.
  int threads = 0;
  // Called about every 0.25 s with (removed so far, removals planned at most).
  std::function<void(size_t, size_t)> progress;
  // Per input vertex: 1 where the input is data, 0 where its value was filled in for a missing
  // cell (ValidityMask); empty: data everywhere. A removal's cost is scaled by the share of data
  // among the vertex and its neighbours (at least kNoDataCostWeight), so the vertices of the
  // no-data region go first and the meshes spend their vertices where there is data.
  std::vector<uint8_t> has_data;
  static constexpr double kNoDataCostWeight = 1e-3;
};

struct Hierarchy {
  Domain domain = Domain::sphere;
  double radius = 1.0;
  int k = 2;
  CostKind cost = CostKind::paper;
  CostRefresh refresh = CostRefresh::eager;
  LockMode lock_mode = LockMode::strict;
  size_t unlock_below = 0;  // where the feature locks ended (BuildOptions::unlock_below*; 0: never)
  std::vector<double> keep_isovalues;

  // Of the input, by original vertex id.
  std::vector<Vec3> positions;
  std::vector<double> original_values;
  std::vector<uint8_t> locked;  // 1 = feature-locked (isovalue, mask) or boundary

  // What remains after the last removal (ids are original ids).
  std::vector<uint32_t> base_vertices;
  std::vector<double> base_values;  // the coarse coefficients, in base_vertices order
  std::vector<Triangle> base_triangles;

  // Removals in the order they happened (finest first). Removal r takes vertex removed[r] whose CCW
  // ring (in T_f) is ring[ring_offset[r] .. ring_offset[r+1]) and fills the hole with the coarse
  // triangles coarse[coarse_offset[r] .. coarse_offset[r+1]) (0-based ring positions).
  std::vector<uint32_t> removed;
  std::vector<double> detail;
  std::vector<uint32_t> ring_offset{0};
  std::vector<uint32_t> ring;
  std::vector<uint32_t> coarse_offset{0};
  std::vector<RingTriangle> coarse;

  size_t n() const { return positions.size(); }
  size_t m() const { return base_vertices.size(); }
  size_t removal_count() const { return removed.size(); }
  std::span<const uint32_t> ring_of(size_t r) const {
    return {ring.data() + ring_offset[r], ring.data() + ring_offset[r + 1]};
  }
  std::span<const RingTriangle> coarse_of(size_t r) const {
    return {coarse.data() + coarse_offset[r], coarse.data() + coarse_offset[r + 1]};
  }
};

struct BuildStats {
  double seconds = 0;
  size_t removals = 0;
  size_t rejected_attempts = 0;  // pops whose removal was refused now (the vertex waited)
  size_t stale_pops = 0;         // CostRefresh::lazy: pops of a stale cost, recomputed and pushed back
  // Why: no valid hole filling (or degree > kMaxRingSize), the stencil reaches too far around the
  // sphere, a degenerate local problem, the stability guard (max_synthesis_gain).
  size_t rejected_fill = 0, rejected_reach = 0, rejected_degenerate = 0, rejected_gain = 0;
  size_t locked = 0;
  int refresh_threads = 1;       // threads that computed costs (BuildOptions::threads)
  double max_roundtrip_error = 0;  // with verify_roundtrip: max |synthesise(analyse(a)) - a|
  size_t max_roundtrip_removal = 0;
};

// Runs the greedy removal on `mesh` (values must be finite). Deterministic: the same input and
// options give the same hierarchy, bit for bit.
Hierarchy build_hierarchy(const ScalarMesh& mesh, const BuildOptions& options,
                          BuildStats* stats = nullptr);

// The paper's cost (1) for a vertex with value `value` at `p` and 1-neighbours `q` / `values`.
double paper_cost(Domain domain, const Vec3& p, double value, std::span<const Vec3> q,
                  std::span<const double> values);

// Vertices whose closed 1-ring crosses one of the isovalues (a value <= iso and a value > iso).
std::vector<uint8_t> isovalue_locks(const ScalarMesh& mesh, std::span<const double> isovalues);

}  // namespace lodglobe
