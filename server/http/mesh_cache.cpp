#include "mesh_cache.hpp"
#include "metrics.hpp"

namespace lodglobe::serve {

MeshCache::Outcome MeshCache::get(const std::string& key, Compute compute, Done done, const Spawn& spawn) {
  std::unique_lock lock(mu_);
  if (auto it = index_.find(key); it != index_.end()) {
    lru_.splice(lru_.begin(), lru_, it->second);
    hits_++;
    Blob b = it->second->second;
    lock.unlock();  // never call out with the lock held: `done` may re-enter the cache
    done(std::move(b), nullptr);
    return Outcome::hit;
  }
  if (auto it = in_flight_.find(key); it != in_flight_.end()) {
    joins_++;
    it->second.push_back(std::move(done));
    return Outcome::joined;
  }
  misses_++;
  in_flight_[key].push_back(std::move(done));
  lock.unlock();
  spawn([this, key, compute = std::move(compute)] {
    Blob blob;
    std::exception_ptr error;
    try {
      blob = compute();
    } catch (...) {
      error = std::current_exception();
    }
    std::vector<Done> waiters;
    {
      std::lock_guard g(mu_);
      waiters = std::move(in_flight_[key]);
      in_flight_.erase(key);
      if (blob && !error) insert_locked(key, blob);
    }
    for (auto& w : waiters) w(blob, error);
  });
  return Outcome::computing;
}

void MeshCache::insert_locked(const std::string& key, Blob blob) {
  if (blob->size() > capacity_) return;
  lru_.emplace_front(key, std::move(blob));
  index_[key] = lru_.begin();
  bytes_ += lru_.front().second->size();
  while (bytes_ > capacity_) {
    auto& [k, b] = lru_.back();
    bytes_ -= b->size();
    index_.erase(k);
    lru_.pop_back();
    evictions_++;
  }
}

MeshCache::Stats MeshCache::stats() const {
  std::lock_guard g(mu_);
  return {hits_, misses_, joins_, evictions_, uint64_t(lru_.size()), uint64_t(bytes_), uint64_t(capacity_)};
}

void MeshCache::render_prometheus(std::string& out) const {
  const Stats s = stats();

  render_scalar(out, "lodglobe_mesh_cache_hits_total", "counter", "/mesh requests answered from the cache.", s.hits);
  render_scalar(out, "lodglobe_mesh_cache_misses_total", "counter", "/mesh requests that computed a mesh.", s.misses);
  render_scalar(out, "lodglobe_mesh_cache_joins_total", "counter", "/mesh requests that waited for an identical one in flight.", s.joins);
  render_scalar(out, "lodglobe_mesh_cache_evictions_total", "counter", "Entries evicted to stay within --cache-mb.", s.evictions);
  render_scalar(out, "lodglobe_mesh_cache_entries", "gauge", "Entries in the mesh cache.", s.entries);
  render_scalar(out, "lodglobe_mesh_cache_bytes", "gauge", "Bytes held by the mesh cache.", s.bytes);
  render_scalar(out, "lodglobe_mesh_cache_capacity_bytes", "gauge", "The cache's byte budget (--cache-mb).", s.capacity);
}

}  // namespace lodglobe::serve
