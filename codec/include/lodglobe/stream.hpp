// The progressive stream: encoding a Hierarchy into a base mesh and chunks of vertex-split records,
// and decoding them back into a Refiner. The byte layout is in codec/FORMAT.md. Standard library,
// Eigen and nlohmann-json only: the decoder is compiled to WebAssembly unchanged.
//
// Stream vertex ids: the base mesh's vertices are 0..m-1 in the order a Draco decoder returns them;
// record r brings back vertex m + r. Record 0 reverses the builder's last removal.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "lodglobe/hierarchy.hpp"
#include "lodglobe/lod_file.hpp"
#include "lodglobe/mesh.hpp"
#include "lodglobe/position_grid.hpp"
#include "lodglobe/refiner.hpp"

namespace lodglobe {

class LatticeLocator;
namespace detail {
class SynthesisPipeline;
struct SynthesisJob;
}

// What a decoder needs besides the bytes (the metadata's "stream" object).
struct StreamParams {
  Domain domain = Domain::sphere;
  int k = 2;
  uint64_t n = 0, m = 0;
  uint32_t chunk_records = 4096;
  PositionGrid grid;
  // Base values and record details are integers times value_step.
  double value_step = 1;
  // The final corrections (the last chunk): integer data are rounded and corrected in integer
  // units (exact reconstruction); other data are corrected in steps of final_step.
  bool integer_values = false;
  double final_step = 1;
  // >= 0: every vertex is a point of the icosphere of this level on `grid`, and records name
  // positions by lattice rank (FORMAT.md, "Records on a lattice"). -1: seed faces and residuals.
  int lattice_level = -1;
  // Records without a lattice: true, the seed face is named by its place in a breadth-first
  // search from the previous record's vertex when it is near (FORMAT.md, "Seed faces near the
  // previous record"); false (files written before), by its slot among all faces.
  bool near_seed = false;

  nlohmann::json to_json() const;
  // Throws InputError naming the field that is missing or out of range.
  static StreamParams from_json(const nlohmann::json& j);
  uint64_t record_count() const { return n - m; }
  // Chunks: ceil(records / chunk_records) record chunks, then one final-corrections chunk.
  uint64_t chunk_count() const { return (record_count() + chunk_records - 1) / chunk_records + 1; }
};

// Thrown for a stream that does not decode (names the chunk and record).
struct StreamError : InputError {
  using InputError::InputError;
};

class StreamDecoder {
 public:
  explicit StreamDecoder(const StreamParams& params);
  ~StreamDecoder();
  StreamDecoder(StreamDecoder&&) noexcept;
  StreamDecoder& operator=(StreamDecoder&&) noexcept;

  // The decoded base mesh: positions in stream order, integer values (value = q * value_step),
  // triangles in stream ids in any order and rotation (they are put in a canonical order).
  void set_base(std::span<const Vec3> positions, std::span<const int32_t> values,
                std::span<const Triangle> triangles);

  // Instead of set_base: continue from a decoder's mesh() taken between chunks (its vertices are
  // stream vertices 0..N-1 and its faces are in the decoder's slot order), e.g. to decode from
  // chunk i on without the chunks before it. `lattice_ids`: that decoder's lattice_ids(), which
  // spares finding every vertex's lattice point again (each is checked against its position).
  void restore(const ScalarMesh& mesh, std::span<const uint32_t> lattice_ids = {});
  // Lattice streams: the lattice point of each stream vertex present (empty before the first
  // record, and for streams without a lattice).
  std::vector<uint32_t> lattice_ids() const;

  // Starts on chunk `index` (its bytes); chunk index must be the one that holds the next record,
  // or the final chunk once every record is applied.
  void begin_chunk(size_t index, std::span<const uint8_t> bytes);
  // Applies up to `max_records` records of the current chunk (the final chunk: all corrections at
  // once); returns how many records were applied. The decoder can stop inside a chunk and go on
  // later: it keeps its position and coder state (the bytes must stay alive until the chunk ends).
  // After a StreamError from a record, every later step() and begin_chunk() throws StreamError.
  size_t step(size_t max_records = SIZE_MAX);
  bool in_chunk() const;
  // Decodes chunk after chunk from `chunk(i)` until `vertices` vertices are present (or the whole
  // stream with the final corrections when vertices == n).
  void refine_to(uint64_t vertices, const std::function<std::span<const uint8_t>(size_t)>& chunk);

  // Decode on two threads (native builds): records' topology on the caller's, their local
  // synthesis on a helper (codec/src/synthesis_pipeline.hpp). The values are the same to the last
  // bit; between calls the decoder is as on one thread. Off by default: the server decodes many
  // requests at once (it turns it on for a long decode alone in flight), a browser worker has no
  // threads; `lodglobe extract` turns it on. Without a thread to be had (a process limit), or in
  // WebAssembly, it runs on one.
  void set_pipelined(bool on);
  bool pipelined() const { return pipelined_; }
  // Records whose synthesis ran on the helper thread (0 unless pipelined with a thread).
  uint64_t helper_records() const { return helper_records_; }

  // The same split across two decoders, e.g. two Web Workers (web/README.md): a reading decoder
  // (set_export) decodes records and changes its topology only, and appends to exported() what each
  // record's synthesis needs instead of synthesising (its values stay the base's, and it does not
  // take the final chunk). An applying decoder takes those bytes with apply_records — the same mesh
  // and values, bit for bit, as decoding the chunks itself — and then the final chunk as usual.
  void set_export(bool on);
  std::vector<uint8_t>& exported() { return exported_; }
  // Applies up to max_records records from the front of `bytes` (as exported; a batch may be
  // consumed in parts): returns how many, `consumed` the bytes they took. StreamError on bytes that
  // are not the next records (naming the record), with the decoder stopped as after a bad chunk.
  size_t apply_records(std::span<const uint8_t> bytes, size_t max_records = SIZE_MAX, size_t* consumed = nullptr);

  const StreamParams& params() const { return params_; }
  uint64_t vertex_count() const;
  uint64_t records_applied() const { return vertex_count() - params_.m; }
  bool complete() const { return final_applied_; }  // every record and the final corrections
  const Refiner& refiner() const { return *refiner_; }
  // The current mesh; vertex i is stream vertex i.
  ScalarMesh mesh() const;

 private:
  struct ChunkState;
  void ensure_lattice();
  StreamParams params_;
  std::unique_ptr<Refiner> refiner_;
  std::unique_ptr<ChunkState> chunk_;
  // Lattice streams: generated at the first record (the base mesh needs none, and a browser
  // draws it first), then kept beside the refiner.
  std::unique_ptr<LatticeLocator> lattice_;
  // A record that fails can leave the refiner half changed (and the lattice not told): the decoder
  // then refuses to go on, with this message.
  std::string failed_;
  bool final_applied_ = false;
  bool pipelined_ = false;
  uint64_t helper_records_ = 0;
  bool export_ = false;
  std::vector<uint8_t> exported_;
  detail::SynthesisPipeline& pipeline();  // made at the first step() or apply_records()
  static void export_job(const detail::SynthesisJob& job, std::vector<uint8_t>& out);
  std::unique_ptr<detail::SynthesisPipeline> pipeline_;  // made at the first step()
};

struct EncodedBase {
  std::vector<uint8_t> bytes;              // e.g. Draco
  std::vector<uint32_t> decoded_order;     // decoded vertex i is input base vertex decoded_order[i]
  std::vector<Vec3> positions;             // as decoded, in decoded order
  std::vector<Triangle> triangles;         // as decoded (decoded ids)
};
// Encodes the base mesh (positions on the grid, values as integers) and reports what a decoder
// will see; lodglobe_codec provides the Draco one.
using BaseEncoder = std::function<EncodedBase(const ScalarMesh& base, const std::vector<int32_t>& values)>;

struct StreamEncodeOptions {
  uint32_t chunk_records = 4096;
  // Bound on the final values' error; < 0: lossless (integer data exactly, otherwise within
  // 1e-6 of the value range).
  double max_error = -1;
  // Quantization step of the base values and of the details; 0: max_error (lossless: 0.5 for
  // integer data).
  double value_step = 0;
  // Called with the decoder's refiner when it holds each of these vertex counts (ascending).
  std::vector<uint64_t> checkpoints;
  // >= 0: the hierarchy's vertices are the points of the icosphere of this level snapped to the
  // grid (lodglobe build --icosphere), and records name them by lattice rank.
  int lattice_level = -1;
  // Without a lattice: name seed faces near the previous record by their place in a search
  // (StreamParams::near_seed). false writes what decoders before it read.
  bool near_seed = true;
  std::function<void(uint64_t vertices, const Refiner& decoder)> on_checkpoint;
  std::function<void(uint64_t done, uint64_t total)> progress;
  // Called with the decoder after the final corrections (the full-resolution result).
  std::function<void(const Refiner& decoder)> on_final;
};

struct StreamSizeStats {  // bits spent on each part of the records
  double position_bits = 0, connectivity_bits = 0, detail_bits = 0, correction_bits = 0;
  uint64_t drift_corrections = 0;  // stencil values corrected inside records
  uint64_t final_bytes = 0, final_nonzero = 0;
  // Lattice streams: records whose polygon of influence was the predicted cavity, whose seed was
  // the face their point falls in, and the rest.
  uint64_t pi_predicted = 0, pi_seed_located = 0, pi_seed_coded = 0;
};

struct EncodedStream {
  StreamParams params;
  EncodedBase base;
  std::vector<std::vector<uint8_t>> chunks;  // record chunks, then the final corrections
  std::vector<uint32_t> stream_to_original;  // stream vertex id -> hierarchy (input) vertex id
  double max_final_error = 0;                // max |decoded final value - input value|
  double max_error_before_final = 0;         // the same before the final corrections
  StreamSizeStats stats;
};

// Encodes `h` (whose positions must lie on `grid`). The encoder runs the decoder: details are
// chosen for the values the decoder will hold (closed loop), and the final corrections are
// computed from the decoder's own result, so the bound on the final values holds by construction.
EncodedStream encode_stream(const Hierarchy& h, const PositionGrid& grid, const StreamEncodeOptions& options,
                            const BaseEncoder& base_encoder);

// True when every value is an integer (ETOPO5's metres): lossless then means exact.
bool all_integers(std::span<const double> values);

}  // namespace lodglobe
