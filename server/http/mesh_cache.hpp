// The /mesh result cache: least recently used entries evicted to stay within a byte budget, and
// single-flight: while a key is being computed, identical requests wait for that one computation
// instead of starting their own (a burst of browsers opening the same globe costs one mesh_at).
// No Beast and no threads of its own: the caller says where computations run (`Spawn`), and each
// request's continuation is called exactly once, on the thread that finished the computation (or
// at once, on the caller's thread, for a hit).
#pragma once
#include <cstdint>
#include <exception>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

namespace lodglobe::serve {

using Blob = std::shared_ptr<const std::string>;

class MeshCache {
 public:
  using Compute = std::function<Blob()>;
  using Done = std::function<void(Blob, std::exception_ptr)>;
  using Spawn = std::function<void(std::function<void()>)>;
  enum class Outcome { hit, joined, computing };

  explicit MeshCache(size_t capacity_bytes) : capacity_(capacity_bytes) {}

  // A hit calls done(blob) before returning. Otherwise the first request for `key` spawns compute()
  // and later ones join it; all get the same blob, or the same exception (nothing is cached then).
  // A blob larger than the whole budget is handed out but not kept.
  Outcome get(const std::string& key, Compute compute, Done done, const Spawn& spawn);

  struct Stats {
    uint64_t hits = 0, misses = 0, joins = 0, evictions = 0, entries = 0, bytes = 0, capacity = 0;
  };
  Stats stats() const;
  void render_prometheus(std::string& out) const;

 private:
  void insert_locked(const std::string& key, Blob blob);

  const size_t capacity_;
  mutable std::mutex mu_;
  std::list<std::pair<std::string, Blob>> lru_;  // front = most recently used
  std::unordered_map<std::string, std::list<std::pair<std::string, Blob>>::iterator> index_;
  std::unordered_map<std::string, std::vector<Done>> in_flight_;
  size_t bytes_ = 0;
  uint64_t hits_ = 0, misses_ = 0, joins_ = 0, evictions_ = 0;
};

}  // namespace lodglobe::serve
