// The global greedy algorithm (paper, section 2) on an OpenMesh dynamic mesh: pop the cheapest
// vertex, fill its hole validly, run the local analysis, write the coarse coefficients, record the
// removal, refresh every cost whose inputs changed.
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <system_error>
#include <thread>

#include "lodglobe/hierarchy.hpp"
#include "lodglobe/indexed_heap.hpp"
#include "lodglobe/local_analysis.hpp"
#include "lodglobe/stencil.hpp"

namespace lodglobe {

double paper_cost(Domain domain, const Vec3& p, double value, std::span<const Vec3> q,
                  std::span<const double> values) {
  // w_i = 1 + dmax - d(M, M_i): geodesic distance on the unit sphere, Euclidean in the plane.
  double d[kMaxRingSize + 8];
  const size_t n = std::min(q.size(), size_t(kMaxRingSize + 8));
  double dmax = 0;
  for (size_t i = 0; i < n; ++i) {
    const double dx = q[i][0] - p[0], dy = q[i][1] - p[1];
    if (domain == Domain::plane) {
      d[i] = std::sqrt(dx * dx + dy * dy);
    } else {
      // Great-circle angle from the chord c: d = 2 asin(c / 2). For short chords the series
      // c + c^3/24 + 3c^5/640 + 5c^7/7168 has a relative error below 5e-15 for c < 0.05 (the next
      // term is 70 c^9 / 589824) and is much cheaper than asin.
      const double c2 = dx * dx + dy * dy + (q[i][2] - p[2]) * (q[i][2] - p[2]);
      const double c = std::sqrt(c2);
      d[i] = c < 0.05 ? c * (1 + c2 * (1.0 / 24 + c2 * (3.0 / 640 + c2 * (5.0 / 7168))))
                      : 2 * std::asin(std::min(1.0, 0.5 * c));
    }
    dmax = std::max(dmax, d[i]);
  }
  double sw = 0, swv = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = 1.0 + dmax - d[i];
    sw += w;
    swv += w * values[i];
  }
  return std::abs(swv / sw - value);
}

std::vector<uint8_t> isovalue_locks(const ScalarMesh& mesh, std::span<const double> isovalues) {
  const size_t n = mesh.vertex_count();
  std::vector<uint8_t> locked(n, 0);
  if (isovalues.empty()) return locked;
  // Per vertex, the min and max over its closed 1-ring; the ring crosses iso when min <= iso < max.
  std::vector<double> lo(mesh.values), hi(mesh.values);
  for (const Triangle& t : mesh.triangles)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        lo[t[a]] = std::min(lo[t[a]], mesh.values[t[b]]);
        hi[t[a]] = std::max(hi[t[a]], mesh.values[t[b]]);
      }
  for (size_t v = 0; v < n; ++v)
    for (double iso : isovalues)
      if (lo[v] <= iso && iso < hi[v]) locked[v] = 1;
  return locked;
}

namespace {

struct Traits : OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using OMesh = OpenMesh::TriMesh_ArrayKernelT<Traits>;
using VH = OpenMesh::VertexHandle;

// The view of the OpenMesh mesh that StencilGatherer reads.
struct OMeshView {
  const OMesh& mesh;
  const std::vector<Vec3>& pos;
  const Vec3& position(uint32_t v) const { return pos[v]; }
  // Raw halfedge rotation (next(opposite(h)) visits every outgoing halfedge of v): cheaper than
  // OpenMesh's circulator objects in this hot loop.
  template <class F>
  void for_each_neighbour(uint32_t v, F f) const {
    const auto h0 = mesh.halfedge_handle(VH(int(v)));
    if (!h0.is_valid()) return;
    auto h = h0;
    do {
      f(uint32_t(mesh.to_vertex_handle(h).idx()));
      h = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(h));
    } while (h != h0);
  }
  template <class F>
  void for_each_face(uint32_t v, F f) const {
    const auto h0 = mesh.halfedge_handle(VH(int(v)));
    if (!h0.is_valid()) return;
    auto h = h0;
    do {
      if (!mesh.is_boundary(h)) {
        const auto n = mesh.next_halfedge_handle(h);
        f(Triangle{v, uint32_t(mesh.to_vertex_handle(h).idx()), uint32_t(mesh.to_vertex_handle(n).idx())});
      }
      h = mesh.next_halfedge_handle(mesh.opposite_halfedge_handle(h));
    } while (h != h0);
  }
};

// A fixed spatial order of the vertices (BuildOptions::order_bins): the Morton (Z-order) index of
// the point on a 2^20 x 2^20 grid over each cube-map face (sphere: the dominant axis and its sign
// pick the face, the other two coordinates divided by it the place), or over the bounding square
// (plane). Consecutive indices are mostly neighbours; the curve's jumps are rare.
uint64_t interleave(uint32_t a, uint32_t b) {
  uint64_t m = 0;
  for (int i = 0; i < 20; ++i) m |= uint64_t((a >> i) & 1) << (2 * i) | uint64_t((b >> i) & 1) << (2 * i + 1);
  return m;
}
std::vector<uint64_t> spatial_order(const ScalarMesh& in) {
  constexpr double kCells = 1 << 20;
  auto cell = [&](double t) { return uint32_t(std::clamp(t * kCells, 0.0, kCells - 1)); };  // t in [0, 1]
  std::vector<uint64_t> key(in.vertex_count());
  if (in.domain == Domain::sphere) {
    for (size_t v = 0; v < key.size(); ++v) {
      const Vec3& p = in.positions[v];
      const int a = dominant_axis(p);
      const double d = std::abs(p[a]);
      const uint64_t face = uint64_t(2 * a + (p[a] < 0 ? 1 : 0));
      const double u = d > 0 ? p[(a + 1) % 3] / d : 0, w = d > 0 ? p[(a + 2) % 3] / d : 0;
      key[v] = face << 40 | interleave(cell(0.5 * (u + 1)), cell(0.5 * (w + 1)));
    }
  } else {
    double lo[2] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max()}, hi[2] = {-lo[0], -lo[1]};
    for (const Vec3& p : in.positions)
      for (int c = 0; c < 2; ++c) lo[c] = std::min(lo[c], p[c]), hi[c] = std::max(hi[c], p[c]);
    const double side = std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-300});
    for (size_t v = 0; v < key.size(); ++v)
      key[v] = interleave(cell((in.positions[v][0] - lo[0]) / side), cell((in.positions[v][1] - lo[1]) / side));
  }
  return key;
}

// One removal's local problem, prepared without changing anything (Builder::try_removal). The
// builder keeps one for itself and one per refresh helper thread.
struct Scratch {
  std::vector<uint32_t> ring, ids;
  std::vector<Vec3> ring_pos;
  std::vector<RingTriangle> tris;
  RingAdjacency joined{};
  StencilGatherer gather;
  LocalStencil stencil;
  LocalOperator op;
  std::vector<double> ring_val, af, ac;
  double detail = 0;
  BuildStats why;  // the rejected_* counts of its attempts
};

// Helper threads for the eager cost refreshes of the full-analysis costs: after a removal, the
// costs to recompute at once (about 19 at K = 2 with lazy refresh, 60 with eager) are independent
// local analyses on a mesh nobody changes meanwhile, so they are shared out by index (helper t takes
// t + 1, t + 1 + T, ...; the caller takes 0, T, ...) and their results applied in order afterwards:
// the hierarchy is the same whatever the number of threads. The threads persist for the whole
// build: a thread per removal (start_task) would cost more than the ~20 analyses it shares.
class RefreshPool {
 public:
  // Fewer analyses than this after a removal are done by the caller alone: handing them out and
  // waiting for the helpers costs more than they save. With lazy refresh a removal re-costs its
  // stencil, about 7 vertices at K = 1 and 19 at K = 2. Measured on ETOPO5 with the l2 cost on this
  // 2-core VM: sharing 7 small K = 1 analyses was slower than one thread (level 7: 11.5 and 10.7 s
  // against 11.0 and 10.4 s), sharing K = 2's 1.75 times faster (level 6: 9.5 s against 16.7 s).
  static constexpr size_t kMinSharedRefreshes = 12;

  // Starts up to `helpers` threads (fewer when the system refuses one: the work is then shared
  // among those that started, or done by the caller alone).
  explicit RefreshPool(int helpers) {
    for (int t = 0; t < helpers; ++t) {
      try {
        threads_.emplace_back([this, t] { loop(t); });
      } catch (const std::system_error&) {
        break;
      }
    }
  }
  ~RefreshPool() {
    stop_ = true;
    generation_.fetch_add(1);
    generation_.notify_all();
    for (auto& t : threads_) t.join();
  }
  int helpers() const { return int(threads_.size()); }

  // f(worker, i) for i in [0, count): worker 0 is the caller, 1.. the helpers. Returns when all
  // are done; rethrows the first exception a helper raised.
  template <class F>
  void run(size_t count, F&& f) {
    count_ = count;
    task_ = [&f](int w, size_t i) { f(w, i); };  // one reference: no allocation per removal
    done_.store(0);
    generation_.fetch_add(1);
    generation_.notify_all();
    std::exception_ptr mine;
    try {
      work(0);
    } catch (...) {
      mine = std::current_exception();
    }
    for (int d = done_.load(); d < helpers(); d = done_.load()) done_.wait(d);
    if (mine) std::rethrow_exception(mine);
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  void work(int w) {
    const size_t workers = threads_.size() + 1;
    for (size_t i = size_t(w); i < count_; i += workers) task_(w, i);
  }

  void loop(int t) {
    uint32_t seen = 0;
    for (;;) {
      generation_.wait(seen);
      seen = generation_.load();
      if (stop_) return;
      try {
        work(t + 1);
      } catch (...) {
        std::lock_guard lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
      }
      done_.fetch_add(1);
      done_.notify_one();
    }
  }

  std::vector<std::thread> threads_;
  std::function<void(int, size_t)> task_;
  size_t count_ = 0;
  std::atomic<uint32_t> generation_{0};
  std::atomic<int> done_{0};
  std::atomic<bool> stop_{false};
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

class Builder {
 public:
  Builder(const ScalarMesh& in, const BuildOptions& opt)
      : in_(in), opt_(opt), heap_(in.vertex_count()) {
    if (opt.k < 1 || opt.k > 8) throw InputError("--k must be between 1 and 8 (got " + std::to_string(opt.k) + ")");
    const size_t n = in.vertex_count();
    if (in.values.size() != n) throw InputError("mesh has " + std::to_string(n) + " vertices but " + std::to_string(in.values.size()) + " values");
    for (size_t v = 0; v < n; ++v)
      if (!std::isfinite(in.values[v])) throw InputError("value of vertex " + std::to_string(v) + " is not finite");
    mesh_.request_vertex_status();
    mesh_.request_edge_status();
    mesh_.request_face_status();
    mesh_.request_halfedge_status();
    mesh_.reserve(n, 3 * n, 2 * n);
    for (const Vec3& p : in.positions) mesh_.add_vertex(OMesh::Point(p[0], p[1], p[2]));
    for (size_t f = 0; f < in.triangles.size(); ++f) {
      const Triangle& t = in.triangles[f];
      for (uint32_t v : t)
        if (v >= n) throw InputError("triangle " + std::to_string(f) + " names vertex " + std::to_string(v) + " of " + std::to_string(n));
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) throw InputError("triangle " + std::to_string(f) + " is degenerate (repeated vertex)");
      auto fh = mesh_.add_face(VH(int(t[0])), VH(int(t[1])), VH(int(t[2])));
      if (!fh.is_valid()) throw InputError("triangle " + std::to_string(f) + " makes the mesh non-manifold or inconsistently oriented");
    }
    values_ = in.values;
    pos_ = in.positions;
    locked_ = isovalue_locks(in, opt.keep_isovalues);
    for (size_t v = 0; v < n; ++v) {
      if (!in.keep.empty() && in.keep[v]) locked_[v] = 1;
      if (mesh_.is_boundary(VH(int(v)))) locked_[v] = 2;  // boundary: always kept (domain never shrinks)
      if (mesh_.valence(VH(int(v))) == 0) locked_[v] = 2;  // isolated vertex: nothing to remove
    }
    if (!(opt.unlock_below_factor >= 0) || !std::isfinite(opt.unlock_below_factor))
      throw InputError("the unlock factor must be a finite number, 0 or more");
    {
      const size_t features = size_t(std::count(locked_.begin(), locked_.end(), uint8_t(1)));
      // (A factor beyond n / features unlocks from the start, as a count beyond n does.)
      const double by_factor = std::min(double(n), opt.unlock_below_factor * double(features));
      unlock_below_ = std::max(opt.unlock_below, size_t(std::llround(by_factor)));
      if (features == 0) unlock_below_ = 0;  // nothing to unlock
    }
    blocked_.assign(n, 0);
    refusals_.assign(n, 0);
    stale_.assign(n, 0);
    visit_.assign(n, 0);
    if (opt.order_bins < 0 || opt.order_bins > 64)
      throw InputError("--order-bins must be between 0 (exact cost order) and 64 (got " + std::to_string(opt.order_bins) + ")");
    if (opt.order_bins > 0) spatial_order_ = spatial_order(in);
    if (opt.threads < 0 || opt.threads > 256)
      throw InputError("--threads must be between 0 (every core) and 256 (got " + std::to_string(opt.threads) + ")");
    // Helpers only pay for the full-analysis costs: the paper's cost is a few dozen flops.
    const int threads = opt.threads > 0 ? opt.threads : int(std::max(1u, std::thread::hardware_concurrency()));
    if (full_analysis_ && threads > 1) {
      pool_ = std::make_unique<RefreshPool>(threads - 1);
      helper_scratch_.resize(size_t(pool_->helpers()));
      if (pool_->helpers() == 0) pool_.reset();
    }
  }

  Hierarchy run(BuildStats* stats) {
    const auto t0 = std::chrono::steady_clock::now();
    const size_t n = in_.vertex_count();
    Hierarchy h;
    h.domain = in_.domain;
    h.radius = in_.radius;
    h.k = opt_.k;
    h.cost = opt_.cost;
    h.refresh = opt_.refresh;
    h.lock_mode = opt_.lock_mode;
    h.unlock_below = unlock_below_;
    h.keep_isovalues = opt_.keep_isovalues;
    h.positions = in_.positions;
    h.original_values = in_.values;
    h.locked.resize(n);
    size_t locked_count = 0;
    for (size_t v = 0; v < n; ++v) {
      h.locked[v] = locked_[v] ? 1 : 0;
      locked_count += locked_[v] ? 1 : 0;
    }

    for (uint32_t v = 0; v < n; ++v) refresh(v);
    size_t alive = n;
    const size_t floor_count = std::max<size_t>(opt_.base_vertices, in_.domain == Domain::sphere ? 4 : 3);
    const size_t planned = n > floor_count ? n - floor_count : 0;
    auto last_report = t0;
    size_t rejected = 0, stale_pops = 0, removed_at_sweep = SIZE_MAX;
    bool unlocked = false;
    for (;;) {
      if (alive <= floor_count) break;
      if (!unlocked && alive <= unlock_below_) {
        // Down to BuildOptions::unlock_below: the feature locks end (boundary vertices stay), and
        // the vertices they held are costed and queued like every other.
        unlocked = true;
        for (uint32_t v = 0; v < n; ++v)
          if (locked_[v] == 1) {
            locked_[v] = 0;
            refresh(v);
          }
      }
      if (heap_.empty()) {
        // Nothing queued: the vertices still waiting after refusals get one more look each on the
        // mesh as it is now (block_after_refusal's wait may outlast the removals left near them);
        // again after every sweep that led to a removal.
        if (removed_at_sweep == h.removed.size()) break;
        removed_at_sweep = h.removed.size();
        for (uint32_t v = 0; v < n; ++v)
          if (blocked_[v] > 0 && refusals_[v] > 0) {
            blocked_[v] = 0;
            refresh(v);
          }
        if (heap_.empty()) break;
      }
      struct { uint32_t vertex; } e{heap_.pop()};
      if (stale_[e.vertex]) {
        // CostRefresh::lazy: its cost is out of date. Recompute it; if it is still the cheapest,
        // go on with it (the analysis just run is the one to commit), else it waits its turn.
        ++stale_pops;
        refresh(e.vertex);
        if (heap_.empty() || heap_.top() != e.vertex) continue;
        heap_.pop();
      }
      if (!prepare(e.vertex)) {
        // Every refusal is geometric (hole, reach, degeneracy, stability), so the vertex waits for
        // changes of the connectivity next to it, not merely of its neighbours' values.
        ++rejected;
        block_after_refusal(e.vertex);
        continue;
      }
      if (opt_.verify_roundtrip) {
        back_.resize(main_.af.size());
        main_.op.synthesise(main_.ac.data(), main_.detail, back_.data());
        for (size_t i = 0; i < main_.af.size(); ++i)
          if (std::abs(back_[i] - main_.af[i]) > max_roundtrip_) {
            max_roundtrip_ = std::abs(back_[i] - main_.af[i]);
            max_roundtrip_at_ = h.removed.size();
          }
      }
      commit(e.vertex, h);
      --alive;
      if (opt_.progress && (h.removed.size() & 4095) == 0) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last_report > std::chrono::milliseconds(250)) {
          opt_.progress(h.removed.size(), planned);
          last_report = now;
        }
      }
    }
    if (opt_.progress) opt_.progress(h.removed.size(), h.removed.size());

    // The base mesh, canonical: vertices by id, triangles rotated to their smallest id and sorted.
    for (uint32_t v = 0; v < n; ++v)
      if (!mesh_.status(VH(int(v))).deleted()) {
        h.base_vertices.push_back(v);
        h.base_values.push_back(values_[v]);
      }
    for (auto fh : mesh_.faces()) {
      Triangle t{};
      int c = 0;
      for (auto v : mesh_.fv_range(fh)) t[c++] = uint32_t(v.idx());
      int r = 0;
      if (t[1] < t[r]) r = 1;
      if (t[2] < t[r]) r = 2;
      h.base_triangles.push_back(Triangle{t[r], t[(r + 1) % 3], t[(r + 2) % 3]});
    }
    std::sort(h.base_triangles.begin(), h.base_triangles.end());
    if (stats) {
      stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      stats->removals = h.removed.size();
      stats->rejected_attempts = rejected;
      stats->stale_pops = stale_pops;
      stats->rejected_fill = stats->rejected_reach = stats->rejected_degenerate = stats->rejected_gain = 0;
      auto add = [stats](const BuildStats& why) {
        stats->rejected_fill += why.rejected_fill;
        stats->rejected_reach += why.rejected_reach;
        stats->rejected_degenerate += why.rejected_degenerate;
        stats->rejected_gain += why.rejected_gain;
      };
      add(main_.why);
      for (const Scratch& helper : helper_scratch_) add(helper.why);
      stats->refresh_threads = pool_ ? pool_->helpers() + 1 : 1;
      stats->locked = locked_count;
      stats->max_roundtrip_error = max_roundtrip_;
      stats->max_roundtrip_removal = max_roundtrip_at_;
    }
    return h;
  }

 private:
  // The CCW 1-ring of an interior vertex, starting at its smallest neighbour id. Walks the
  // outgoing halfedges: for h = M->a in face (M, a, b), the next one counter-clockwise is M->b,
  // the opposite of prev(h) = b->M.
  bool ring_of(uint32_t v, std::vector<uint32_t>& ring) const {
    ring.clear();
    const VH vh{int(v)};
    const auto h0 = mesh_.halfedge_handle(vh);
    if (!h0.is_valid()) return false;
    auto h = h0;
    size_t start = 0;
    do {
      if (mesh_.is_boundary(h)) return false;
      const uint32_t a = uint32_t(mesh_.to_vertex_handle(h).idx());
      if (ring.empty() || a < ring[start]) start = ring.size();
      ring.push_back(a);
      if (ring.size() > size_t(kMaxRingSize) + 1) return false;
      h = mesh_.opposite_halfedge_handle(mesh_.prev_halfedge_handle(h));
    } while (h != h0);
    if (ring.size() < 3) return false;
    std::rotate(ring.begin(), ring.begin() + long(start), ring.end());
    return true;
  }

  // Tries the removal of v without changing anything: ring, hole filling, local problem, into `s`.
  // Reads the mesh, positions and values only, so helper threads run it at once on their own
  // scratch. A cost refresh leaves out the stability guard (`check_gain`; 10 % of an l2 build): a
  // vertex that fails it is refused when it is popped, on the mesh as it is then (codec/README.md,
  // "Refreshing costs").
  bool try_removal(uint32_t v, bool check_gain, Scratch& s) const {
    if (!ring_of(v, s.ring)) return false;
    if (int(s.ring.size()) > kMaxRingSize) return false;
    s.ring_pos.resize(s.ring.size());
    for (size_t i = 0; i < s.ring.size(); ++i) s.ring_pos[i] = pos_[s.ring[i]];
    // Which ring vertices are already joined: one walk around each (a few dozen steps), instead of
    // a halfedge search per diagonal the hole filling considers.
    const size_t l = s.ring.size();
    for (size_t i = 0; i < l; ++i) {
      uint64_t bits = 0;
      view_.for_each_neighbour(s.ring[i], [&](uint32_t u) {
        for (size_t j = 0; j < l; ++j)
          if (s.ring[j] == u) bits |= uint64_t(1) << j;
      });
      s.joined[i] = bits;
    }
    if (!retriangulate(in_.domain, s.ring_pos, s.joined, s.tris)) return ++s.why.rejected_fill, false;
    if (!s.gather.gather(view_, in_.domain, v, s.ring, s.tris, opt_.k, s.stencil, s.ids))
      return ++s.why.rejected_reach, false;
    if (s.op.assemble(s.stencil) != AssembleStatus::ok) return ++s.why.rejected_degenerate, false;
    if (check_gain && !gain_ok(s)) return false;
    s.af.resize(size_t(s.stencil.k) + 1);
    for (int i = 0; i <= s.stencil.k; ++i) s.af[i] = values_[s.ids[i]];
    s.ac.resize(size_t(s.stencil.k));
    s.op.analyse(s.af.data(), s.ac.data(), s.detail);
    return true;
  }

  // try_removal into the builder's own scratch, remembering what it holds.
  bool attempt(uint32_t v, bool check_gain = true) {
    prepared_ = kNone;
    if (!try_removal(v, check_gain, main_)) return false;
    prepared_ = v;
    prepared_gain_checked_ = check_gain;
    return true;
  }

  bool gain_ok(Scratch& s) const {
    if (opt_.max_synthesis_gain > 0 && !(s.op.synthesis_gain() <= opt_.max_synthesis_gain))
      return ++s.why.rejected_gain, false;
    return true;
  }

  // Before a removal: the analysis of v, complete with the stability guard, in the scratch.
  bool prepare(uint32_t v) {
    if (prepared_ != v) return attempt(v);
    if (prepared_gain_checked_) return true;
    if (!gain_ok(main_)) return prepared_ = kNone, false;
    prepared_gain_checked_ = true;
    return true;
  }

  // Applies the removal prepared by attempt(v).
  void commit(uint32_t v, Hierarchy& h) {
    prepared_ = kNone;  // the mesh and values change: no analysis stays current
    h.removed.push_back(v);
    h.detail.push_back(main_.detail);
    h.ring.insert(h.ring.end(), main_.ring.begin(), main_.ring.end());
    h.ring_offset.push_back(uint32_t(h.ring.size()));
    h.coarse.insert(h.coarse.end(), main_.tris.begin(), main_.tris.end());
    h.coarse_offset.push_back(uint32_t(h.coarse.size()));
    for (int i = 1; i <= main_.stencil.k; ++i) values_[main_.ids[i]] = main_.ac[i - 1];
    const int k = main_.stencil.k;
    changed_.assign(main_.ids.begin() + 1, main_.ids.begin() + 1 + k);

    mesh_.delete_vertex(VH(int(v)), false);
    add_faces_in_ear_order();
    // The connectivity changed around the ring: its vertices and their neighbours may be
    // removable now.
    // One change per removal for each vertex next to the ring (visit_ marks the ones counted).
    ++generation_;
    auto one_change = [this](uint32_t w) {
      if (visit_[w] == generation_) return;
      visit_[w] = generation_;
      if (blocked_[w] > 0) --blocked_[w];
    };
    for (uint32_t r : main_.ring) {
      one_change(r);
      view_.for_each_neighbour(r, one_change);
    }

    // Refresh every vertex whose cost inputs changed. Paper cost: own value and 1-ring, so the
    // closed 1-ring of the changed set. |b| and L2: the whole local problem, so its K-ring.
    const int reach = full_analysis_ ? opt_.k : 1;
    ++generation_;
    std::vector<uint32_t>& frontier = frontier_;
    frontier.clear();
    for (uint32_t u : changed_) {
      visit_[u] = generation_;
      frontier.push_back(u);
    }
    size_t begin = 0;
    for (int d = 0; d < reach; ++d) {
      const size_t end = frontier.size();
      for (size_t i = begin; i < end; ++i)
        view_.for_each_neighbour(frontier[i], [&](uint32_t wi) {
          if (visit_[wi] != generation_) {
            visit_[wi] = generation_;
            frontier.push_back(wi);
          }
        });
      begin = end;
    }
    // Lazy: changed_ (the frontier's head) is re-costed now: its coefficients were just re-fitted,
    // so its costs moved most, and mostly down, which a stale key would hide. The rest, whose
    // stencils changed only towards their edge, are re-costed when they reach the top.
    const bool lazy = opt_.refresh == CostRefresh::lazy && full_analysis_;
    eager_.clear();
    for (size_t i = 0; i < frontier.size(); ++i) {
      const uint32_t u = frontier[i];
      if (lazy && i >= changed_.size() && heap_.contains(u)) stale_[u] = 1;
      else eager_.push_back(u);
    }
    if (pool_ && eager_.size() >= RefreshPool::kMinSharedRefreshes) {
      // The analyses on the helpers too, then the heap updated in frontier order as refresh()
      // would have, one vertex after another.
      results_.resize(eager_.size());
      pool_->run(eager_.size(), [this](int w, size_t i) {
        results_[i] = evaluate(eager_[i], w == 0 ? main_ : helper_scratch_[size_t(w - 1)]);
      });
      for (size_t i = 0; i < eager_.size(); ++i) apply(eager_[i], results_[i]);
    } else {
      for (uint32_t u : eager_) refresh(u);
    }
  }

  // A vertex refused when popped waits for changes of the connectivity next to it: one after its
  // first refusal, then twice as many after each further one, up to 64. Most refused vertices pass
  // at the next try, but a few are refused again and again as their surroundings coarsen (ETOPO5
  // level 7: 2,658 vertices refused 45,888 times, one of them 269 times), each a whole analysis.
  void block_after_refusal(uint32_t v) {
    const unsigned r = refusals_[v] < 255 ? ++refusals_[v] : 255;
    blocked_[v] = uint8_t(1u << std::min(r - 1, 6u));
  }

  void add_faces_in_ear_order() {
    // OpenMesh fills a hole safely when every added triangle shares two edges with the hole's
    // current boundary (an ear): order the triangulation accordingly. The boundary is kept as
    // directed edges between ring positions, one bit each (bit j of open[i]: the edge i -> j).
    const auto& tris = main_.tris;
    const size_t l = main_.ring.size(), count = tris.size();
    std::array<uint64_t, kMaxRingSize> open{};
    for (size_t i = 0; i < l; ++i) open[i] |= uint64_t(1) << ((i + 1) % l);
    auto is_open = [&](int a, int b) { return (open[size_t(a)] >> b) & 1; };
    uint64_t done = 0;  // a hole has at most kMaxRingSize - 2 triangles
    for (size_t added = 0; added < count; ++added) {
      size_t pick = count;
      for (size_t t = 0; t < count && pick == count; ++t) {
        if ((done >> t) & 1) continue;
        int on_boundary = 0;
        for (int e = 0; e < 3; ++e) on_boundary += is_open(tris[t][e], tris[t][(e + 1) % 3]) ? 1 : 0;
        if (on_boundary >= 2 || (on_boundary >= 1 && added + 1 == count)) pick = t;
      }
      if (pick == count) pick = size_t(std::countr_one(done));
      done |= uint64_t(1) << pick;
      for (int e = 0; e < 3; ++e) {
        const int a = tris[pick][e], b = tris[pick][(e + 1) % 3];
        if (is_open(a, b)) open[size_t(a)] &= ~(uint64_t(1) << b);
        else open[size_t(b)] |= uint64_t(1) << a;
      }
      const auto& r = main_.ring;
      auto fh = mesh_.add_face(VH(int(r[tris[pick][0]])), VH(int(r[tris[pick][1]])), VH(int(r[tris[pick][2]])));
      if (!fh.is_valid()) throw std::logic_error("builder: OpenMesh refused a hole triangle");
    }
  }

  // What a cost refresh finds for one vertex: nothing to queue (locked for good, deleted, waiting),
  // not removable now (blocked until the connectivity next to it changes), or a cost.
  struct Evaluation {
    enum Kind : uint8_t { none, blocked, queued } kind = none;
    double cost = 0;
  };

  // The cost of v from the current mesh and values, into scratch `s` (full-analysis costs); reads
  // only, so helper threads run it at once.
  Evaluation evaluate(uint32_t v, Scratch& s) const {
    if (locked_[v] == 2) return {};
    if (locked_[v] && opt_.lock_mode == LockMode::strict) return {};
    const VH vh{int(v)};
    if (mesh_.status(vh).deleted() || blocked_[v]) return {};
    if (!full_analysis_) {
      // Only the neighbours' positions and values matter, in any order.
      s.ring_pos.clear();
      s.ring_val.clear();
      view_.for_each_neighbour(v, [&](uint32_t u) {
        s.ring_pos.push_back(pos_[u]);
        s.ring_val.push_back(values_[u]);
      });
      if (s.ring_pos.size() < 3 || s.ring_pos.size() > size_t(kMaxRingSize)) return {};
      return {Evaluation::queued, paper_cost(in_.domain, pos_[v], values_[v], s.ring_pos, s.ring_val) * data_weight(v)};
    }
    // Not removable now: waits for a change around it.
    if (!try_removal(v, /*check_gain=*/false, s)) return {Evaluation::blocked, 0};
    const double cost = opt_.cost == CostKind::detail ? std::abs(s.detail) : std::sqrt(s.op.removal_error2(s.af.data()));
    return {Evaluation::queued, cost * data_weight(v)};
  }

  // BuildOptions::has_data: the share of data among v and its current neighbours (1 without a mask).
  double data_weight(uint32_t v) const {
    if (opt_.has_data.empty()) return 1.0;
    int with = opt_.has_data[v], all = 1;
    view_.for_each_neighbour(v, [&](uint32_t u) {
      with += opt_.has_data[u];
      ++all;
    });
    return std::max(BuildOptions::kNoDataCostWeight, double(with) / double(all));
  }

  void apply(uint32_t v, const Evaluation& e) {
    heap_.erase(v);
    stale_[v] = 0;
    if (e.kind == Evaluation::blocked) blocked_[v] = 1;
    if (e.kind != Evaluation::queued) return;
    if (opt_.order_bins > 0) {
      // Near-equal costs in one bin, taken in spatial order (BuildOptions::order_bins).
      const double bin = std::floor(std::log2(std::max(e.cost, 1e-300)) * double(opt_.order_bins));
      heap_.set(v, IndexedHeap::Key{locked_[v] ? 1u : 0u, bin, spatial_order_[v]});
    } else {
      heap_.set(v, IndexedHeap::Key{locked_[v] ? 1u : 0u, e.cost});
    }
  }

  // Recomputes v's cost on this thread. The scratch then holds v's analysis, which a pop of v right
  // after can commit (prepare()).
  void refresh(uint32_t v) {
    const Evaluation e = evaluate(v, main_);
    prepared_ = e.kind == Evaluation::queued && full_analysis_ ? v : kNone;
    prepared_gain_checked_ = false;
    apply(v, e);
  }

  const ScalarMesh& in_;
  const BuildOptions& opt_;
  // detail and l2: a cost is a whole local analysis (K-ring inputs, helper threads, lazy refresh);
  // the paper's cost reads the 1-ring only.
  const bool full_analysis_ = opt_.cost != CostKind::paper;
  OMesh mesh_;
  std::vector<Vec3> pos_;
  const OMeshView view_{mesh_, pos_};  // what the stencil gatherer and the raw neighbour walks read
  std::vector<double> values_;
  std::vector<uint8_t> locked_;
  size_t unlock_below_ = 0;  // the feature locks end when the mesh is down to this (0: never)
  std::vector<uint8_t> blocked_;   // > 0: refused; waits for this many connectivity changes next to it
  std::vector<uint8_t> refusals_;  // times refused when popped (saturates at 255)
  std::vector<uint8_t> stale_;  // CostRefresh::lazy: the heap key predates a change in the stencil
  static constexpr uint32_t kNone = UINT32_MAX;
  uint32_t prepared_ = kNone;   // the vertex whose successful attempt() the scratch below holds
  bool prepared_gain_checked_ = false;  // ... and whether that attempt ran the stability guard
  std::vector<uint64_t> spatial_order_;  // BuildOptions::order_bins > 0 only
  std::vector<uint32_t> visit_;
  uint32_t generation_ = 0;
  IndexedHeap heap_;

  // Scratch, reused across removals: the builder's own analysis (the one a removal commits), and
  // the refresh helpers' (BuildOptions::threads).
  Scratch main_;
  std::vector<Scratch> helper_scratch_;
  std::unique_ptr<RefreshPool> pool_;
  std::vector<uint32_t> changed_, frontier_, eager_;
  std::vector<Evaluation> results_;
  std::vector<double> back_;
  double max_roundtrip_ = 0;
  size_t max_roundtrip_at_ = 0;
};

}  // namespace

Hierarchy build_hierarchy(const ScalarMesh& mesh, const BuildOptions& options, BuildStats* stats) {
  if (!options.has_data.empty() && options.has_data.size() != mesh.vertex_count())
    throw InputError("build: has_data holds " + std::to_string(options.has_data.size()) + " flags for " +
                     std::to_string(mesh.vertex_count()) + " vertices");
  Builder b(mesh, options);
  return b.run(stats);
}

}  // namespace lodglobe
