#include "keyframes.hpp"
#include "metrics.hpp"

#include <algorithm>

namespace lodglobe::serve {

size_t KeyframeCache::keyframe_bytes(const Keyframe& k) {
  const ScalarMesh& m = k.mesh;
  return sizeof(Keyframe) + m.positions.capacity() * sizeof(Vec3) + m.values.capacity() * sizeof(double) +
         m.triangles.capacity() * sizeof(Triangle) + m.keep.capacity() + k.lattice_ids.capacity() * sizeof(uint32_t);
}

void KeyframeCache::set_budget(size_t bytes) {
  std::lock_guard g(mu_);
  budget_ = bytes;
  trim_locked();
}

void KeyframeCache::trim_locked() {
  while (bytes_ > budget_ && !lru_.empty()) {
    Entry& e = lru_.back();
    bytes_ -= keyframe_bytes(*e.keyframe);
    index_.erase({e.id, e.vertices});
    lru_.pop_back();
    evictions_++;
  }
}

void KeyframeCache::keep_locked(const std::string& id, uint64_t vertices, std::shared_ptr<const Keyframe> keyframe) {
  const size_t b = keyframe_bytes(*keyframe);
  if (b > budget_ || index_.count({id, vertices})) return;  // too big to keep, or kept meanwhile by another request
  lru_.push_front(Entry{id, vertices, std::move(keyframe)});
  index_[{id, vertices}] = lru_.begin();
  bytes_ += b;
  kept_++;
  trim_locked();
}

ScalarMesh KeyframeCache::mesh_at(const std::string& id, const LodDataset& lod, uint64_t vertices,
                                  const std::atomic<bool>* cancel) {
  const uint64_t m = lod.m(), n = lod.n();
  if (vertices < m || vertices > n) return lod.mesh_at(vertices);  // its range error
  const uint64_t cr = lod.params().chunk_records;
  // The last chunk boundary at or below the target; restore() takes meshes at boundaries only, and
  // not at n (the final corrections follow the last records).
  const uint64_t boundary = m + (vertices - m) / cr * cr;

  std::shared_ptr<const Keyframe> from;
  bool keeping = false;
  {
    std::lock_guard g(mu_);
    keeping = budget_ > 0;
    auto it = index_.upper_bound({id, vertices});
    if (it != index_.begin() && (--it)->first.first == id) {
      lru_.splice(lru_.begin(), lru_, it->second);  // most recently used
      from = it->second->keyframe;
      hits_++;
    } else {
      misses_++;
    }
  }
  StreamDecoder dec = from ? StreamDecoder(lod.params()) : lod.decoder();
  if (from) dec.restore(from->mesh, from->lattice_ids);
  struct InFlight {
    std::atomic<int>& count;
    const int others = count.fetch_add(1);
    ~InFlight() { count.fetch_sub(1); }
  } in_flight{decoding_};
  const uint64_t start = dec.vertex_count();
  dec.set_pipelined(two_threads_when_alone_.load() && in_flight.others == 0 && vertices - start >= min_records_two_threads_.load());
  auto chunk = [&](size_t i) {
    if (cancel && cancel->load(std::memory_order_relaxed)) throw DecodeCancelled();
    return lod.file().chunk_bytes(i);
  };
  if (keeping && boundary > start && boundary < n) {
    auto keep_here = [&](uint64_t at) {
      dec.refine_to(at, chunk);
      auto snapshot = std::make_shared<const Keyframe>(Keyframe{dec.mesh(), dec.lattice_ids()});
      std::lock_guard g(mu_);
      keep_locked(id, at, std::move(snapshot));
    };
    // On the way there, the chunk boundaries at about twice the vertices of the last one kept (or
    // of the start): a later request anywhere below this one then decodes from at most about half
    // its own count, not from the base (the first request at 100k vertices of level 8 decodes
    // ~96k records). They cost copies of meshes that sum to less than the last one.
    for (uint64_t last = std::max(start, m);;) {
      const uint64_t b = m + (2 * last - m + cr - 1) / cr * cr;  // the first boundary at or above twice the last
      if (b >= boundary) break;
      keep_here(b);
      last = b;
    }
    keep_here(boundary);
  }
  dec.refine_to(vertices, chunk);
  ScalarMesh out = dec.mesh();
  out.radius = lod.base().radius;
  {
    std::lock_guard g(mu_);
    records_ += vertices - start;
    records_two_ += dec.helper_records();
  }
  return out;
}

KeyframeCache::Stats KeyframeCache::stats() const {
  std::lock_guard g(mu_);
  return Stats{hits_, misses_, kept_, evictions_, uint64_t(lru_.size()), uint64_t(bytes_), uint64_t(budget_), records_, records_two_};
}

void KeyframeCache::render_prometheus(std::string& out) const {
  const Stats s = stats();

  render_scalar(out, "lodglobe_keyframe_hits_total", "counter", "/mesh decodes that started at a kept chunk-boundary mesh", s.hits);
  render_scalar(out, "lodglobe_keyframe_misses_total", "counter", "/mesh decodes that started at the base mesh", s.misses);
  render_scalar(out, "lodglobe_keyframe_kept_total", "counter", "chunk-boundary meshes kept", s.kept);
  render_scalar(out, "lodglobe_keyframe_evictions_total", "counter", "kept meshes dropped for the budget", s.evictions);
  render_scalar(out, "lodglobe_keyframe_bytes", "gauge", "bytes of kept meshes", s.bytes);
  render_scalar(out, "lodglobe_keyframe_budget_bytes", "gauge", "--keyframe-mb", s.budget);
  render_scalar(out, "lodglobe_mesh_records_decoded_total", "counter", "records applied to make /mesh results", s.records_decoded);
  render_scalar(out, "lodglobe_mesh_records_two_threads_total", "counter", "of those, synthesised on a second thread (a decode alone in flight)",
                s.records_on_two_threads);
}

}  // namespace lodglobe::serve
