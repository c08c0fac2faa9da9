// Decoder keyframes for /mesh: the refiner's mesh at chunk boundaries, kept so that a request for
// a vertex count never asked before decodes only from the nearest earlier boundary instead of from
// the base (at level 8, ~96k records from the base take ~2.7 s; a chunk is 4,096 records).
//
// Kept lazily: a decode from keyframe K (or the base) to N stops at the last chunk boundary B <= N
// on its way and keeps the mesh there, so the next requests near N (a slider, the same view at
// another target, other formats) start at B; it also keeps the boundaries at about twice the
// vertices of the last one kept (from K), so a later request below N starts at least half-way. Least recently used keyframes are dropped to stay
// within a byte budget shared by all data sets (--keyframe-mb).
//
// A keyframe is the mesh and, for lattice streams, each vertex's lattice point (restoring from the
// points is a few milliseconds; finding them again from the positions took a tenth of a request).
//
// Exactness: StreamDecoder::restore(mesh at a chunk boundary) continues exactly as the decoder that
// made the mesh would have (codec's test "starting at chunk i from the mesh at its start equals
// sequential decoding"), so the result is byte for byte LodDataset::mesh_at (test_serve checks it).
#pragma once
#include <atomic>
#include <stdexcept>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "lodglobe/lod_dataset.hpp"

namespace lodglobe::serve {

struct DecodeCancelled : std::runtime_error {
  DecodeCancelled() : std::runtime_error("decoding cancelled (the server is stopping)") {}
};

class KeyframeCache {
 public:
  explicit KeyframeCache(size_t budget_bytes = 128u << 20) : budget_(budget_bytes) {}
  void set_budget(size_t bytes);
  // A decode of at least `min_records` records that is the only one in flight takes a second
  // thread (StreamDecoder::set_pipelined: the records read on one, the values synthesised on the
  // other); with others in flight the cores are serving those, and it keeps to one; so do short
  // decodes from a keyframe, for which the helper's start (at K = 1 a copy of the mesh) would cost
  // more than it saves. Off: always one (lodglobe serve --decode-threads 1).
  void set_two_threads_when_alone(bool on, uint64_t min_records = 16384) {
    two_threads_when_alone_ = on;
    min_records_two_threads_ = min_records;
  }

  // lod.mesh_at(vertices), from the nearest kept keyframe at or below `vertices`; keeps the chunk
  // boundary just below `vertices` when it is past that keyframe. `id` names the data set (the
  // cache is shared). Thread-safe; decoding runs outside the lock. Throws as mesh_at does, and
  // DecodeCancelled between chunks once *cancel is set (the keyframes kept so far stay).
  ScalarMesh mesh_at(const std::string& id, const LodDataset& lod, uint64_t vertices,
                     const std::atomic<bool>* cancel = nullptr);

  struct Stats {
    uint64_t hits = 0;       // decodes that started at a keyframe
    uint64_t misses = 0;     // decodes that started at the base
    uint64_t kept = 0, evictions = 0, entries = 0, bytes = 0, budget = 0;
    uint64_t records_decoded = 0;  // records applied by mesh_at calls, all data sets
    uint64_t records_on_two_threads = 0;  // of those, synthesised on a helper thread (set_two_threads_when_alone)
  };
  Stats stats() const;
  void render_prometheus(std::string& out) const;

  struct Keyframe {
    ScalarMesh mesh;
    std::vector<uint32_t> lattice_ids;  // StreamDecoder::lattice_ids(); empty without a lattice
  };
  static size_t keyframe_bytes(const Keyframe& k);

 private:
  struct Entry {
    std::string id;
    uint64_t vertices;
    std::shared_ptr<const Keyframe> keyframe;
  };
  using Lru = std::list<Entry>;  // front: most recently used
  void keep_locked(const std::string& id, uint64_t vertices, std::shared_ptr<const Keyframe> keyframe);
  void trim_locked();

  mutable std::mutex mu_;
  size_t budget_;
  size_t bytes_ = 0;
  Lru lru_;
  std::map<std::pair<std::string, uint64_t>, Lru::iterator> index_;
  uint64_t hits_ = 0, misses_ = 0, kept_ = 0, evictions_ = 0, records_ = 0, records_two_ = 0;
  std::atomic<bool> two_threads_when_alone_{true};
  std::atomic<uint64_t> min_records_two_threads_{16384};
  std::atomic<int> decoding_{0};  // mesh_at calls decoding now
};

}  // namespace lodglobe::serve
