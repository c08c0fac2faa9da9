// The data sets being served: every .lod in --data, opened (memory-mapped) and validated once at
// start; a bad file is logged with the reason and skipped. Loaded on a background thread so that
// /healthz answers at once and /readyz says when the data is there.
#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "keyframes.hpp"
#include "lodglobe/lod_dataset.hpp"

namespace lodglobe::serve {

// The .lod file open once more, for sendfile(2): the WebSocket stream hands the kernel the page
// cache's pages instead of copying them out of the mapping. Checked at load to be the mapped inode.
struct FileHandle {
  int fd = -1;
  explicit FileHandle(int f) : fd(f) {}
  FileHandle(const FileHandle&) = delete;
  FileHandle& operator=(const FileHandle&) = delete;
  ~FileHandle();
};

struct Dataset {
  std::string id;    // the file stem
  std::string path;
  std::shared_ptr<const LodDataset> lod;
  // null when the data set was added from memory (tests) or the file changed while it was opened:
  // the stream then writes from the mapping.
  std::shared_ptr<const FileHandle> file;
  std::string fingerprint;  // hex digest of the file's CRCs: part of every ETag, changes with the bytes
  uint32_t base_crc = 0;
  uint64_t chunk_records = 0;  // records per chunk (the last may hold fewer)
  nlohmann::json summary;      // one entry of GET /api/v1/datasets
  std::string detail_json;     // the body of GET /api/v1/datasets/{id}
  // The stream's hello message without its per-session fields and closing brace, serialized once
  // (a dump of the metadata per session was a measurable part of a short stream's cost).
  std::string hello_head;

  uint64_t n() const { return lod->n(); }
  uint64_t m() const { return lod->m(); }
  uint64_t records() const { return lod->file().record_count(); }
};

// A bad request parameter: `detail` says what was wrong and what is valid; → 400 / close 1008.
struct BadParameter {
  std::string detail;
};

// The vertex count a client asked for: by count (m..n), by relative L2 error (>= 0, via the
// metadata's error curve) or by fraction of n (0..1, at least m). Throws BadParameter.
uint64_t resolve_vertices(const Dataset& d, std::string_view kind, std::string_view text);
uint64_t resolve_vertices(const Dataset& d, std::string_view kind, double value);

class Catalog {
 public:
  // Loads every *.lod directly in `dir` (sorted by name; not recursive). Logs one line per file.
  // Safe to call once, from any thread, while readers poll ready().
  void load_dir(const std::filesystem::path& dir);
  // Adds one already opened data set (tests, benchmarks). `file`: the same file open for reading
  // (optional, see Dataset::file).
  void add(const std::string& id, const std::string& path, std::shared_ptr<const LodDataset> lod,
           std::shared_ptr<const FileHandle> file = nullptr);
  void mark_ready() { ready_.store(true, std::memory_order_release); }

  bool ready() const { return ready_.load(std::memory_order_acquire); }
  // Only valid once ready(): the set never changes afterwards, so readers need no lock.
  const Dataset* find(std::string_view id) const;
  const std::vector<std::shared_ptr<const Dataset>>& all() const { return datasets_; }
  size_t failed() const { return failed_; }
  std::string list_json() const;
  // Decoder keyframes of every data set, for /mesh (keyframes.hpp).
  KeyframeCache& keyframes() const { return keyframes_; }

 private:
  mutable KeyframeCache keyframes_;
  std::vector<std::shared_ptr<const Dataset>> datasets_;
  size_t failed_ = 0;
  std::atomic<bool> ready_{false};
};

}  // namespace lodglobe::serve
