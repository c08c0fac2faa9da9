// A stream decoder on two threads: the records read on the caller's, their local synthesis on a
// helper. Internal to codec/src (StreamDecoder::set_pipelined).
//
// Why it can be split: a record's local problem (its stencil, the operator assembled from it)
// depends on positions and connectivity only, and the connectivity after a record follows from the
// record alone — the lattice's point location, the predicted cavity and the polygon-of-influence
// walk read positions and faces, never values. So the caller's thread decodes record after record
// and changes its mesh, and the helper synthesises the values in record order (the caller never
// reads them during a step). Where the gathering of each stencil runs decides the balance: on the
// caller's thread (the helper assembles and synthesises), or on the helper, which then keeps a copy
// of the mesh, applies the same records to it and gathers there (the copy costs the mesh's memory
// once more, not the values'). Measured on this VM (perf, level 8): at K = 1 reading the records
// is about three quarters of a decode, so the helper gathers; at K = 2 the caller does. The values
// are the same to the last bit: each record's synthesis is the same arithmetic on the same inputs,
// in the same order, as on one thread.
//
// Between calls of StreamDecoder::step the helper is idle (step drains the pipeline before it
// returns), so everything outside step sees a decoder as if it ran on one thread. A record whose
// synthesis fails stops the pipeline; the decoder then refuses to go on, as after any record error.
// When no thread can be had (a process limit), or in WebAssembly, every job runs at once on the
// caller's thread, from the stencil the caller gathered: the same code with a queue of one.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lodglobe/local_analysis.hpp"
#include "lodglobe/refiner.hpp"

namespace lodglobe::detail {

// What one record leaves for its synthesis.
struct SynthesisJob {
  size_t chunk = 0;  // for the error message
  uint64_t record = 0;
  uint32_t vertex = 0;
  Vec3 position{};
  std::vector<uint32_t> ring;  // the record's polygon of influence (threaded: the helper's copy inserts it)
  std::vector<RingTriangle> coarse;
  double value_delta = 0;  // the change of the new vertex's value (LocalOperator::synthesise_value)
  // Inline: the stencil the caller gathered (Refiner::insert_topology); threaded: the helper's.
  LocalStencil stencil;
  std::vector<uint32_t> ids;
  // Drift corrections after the synthesis: (local index, value change), in stream order.
  std::vector<std::pair<uint32_t, double>> corrections;
};

// Thrown by SynthesisPipeline when a job's local problem is degenerate: the whole message, naming
// the chunk and record.
struct SynthesisFailure {
  std::string message;
};

class SynthesisPipeline {
 public:
  // `refiner`: the decoder's, as it is now; its values are the ones synthesised (its storage must
  // not move: reserve every vertex first). threaded = false: every job runs inside submit().
  // helper_gathers: the helper keeps a copy of the mesh and gathers each stencil itself (the caller
  // only changes its topology); otherwise the caller gathers and the helper assembles and
  // synthesises. Which balances the threads depends on K (StreamDecoder::step chooses).
  SynthesisPipeline(Refiner& refiner, bool threaded, bool helper_gathers);
  ~SynthesisPipeline();
  SynthesisPipeline(const SynthesisPipeline&) = delete;
  SynthesisPipeline& operator=(const SynthesisPipeline&) = delete;

  // The slot for the next record (waits while every slot is queued). Throws SynthesisFailure when an
  // earlier job failed.
  SynthesisJob& next();
  // Hands over the slot from next(): runs it now, or queues it for the helper.
  void submit();
  // Waits until every submitted job has run; throws SynthesisFailure for the first that failed.
  void drain();
  bool threaded() const { return helper_ != nullptr; }
  // The caller changes the topology only (Refiner::insert_topology without a stencil, and
  // local_count for the corrections) and fills the job's record; otherwise it gathers the stencil.
  bool helper_gathers() const;

 private:
  // The synthesis of one job, on whichever thread runs it. Returns false when its problem is
  // degenerate (nothing written then).
  struct Stage {
    LocalOperator op;
    std::vector<double> ac, af;
    // `mesh`: the helper's copy, which inserts the record and gathers its stencil first; null
    // inline (the stencil is gathered).
    bool run(SynthesisJob& job, Refiner* mesh, double* values);
  };
  static std::string failure_message(const SynthesisJob& job);
  void helper_loop();

  static constexpr uint32_t kSlots = 64;  // a power of two
  std::vector<SynthesisJob> jobs_;
  double* values_;  // the decoder refiner's value_storage()
  Stage inline_stage_;
  // Counters that only grow (modulo 2^32): jobs submitted by the caller, jobs finished by the
  // helper. Slot i % kSlots is free when i - finished < kSlots.
  alignas(64) std::atomic<uint32_t> submitted_{0};
  alignas(64) std::atomic<uint32_t> finished_{0};
  alignas(64) std::atomic<bool> stop_{false};
  std::atomic<bool> failed_{false};
  std::string failure_;  // written by the helper before failed_ is set
  struct Helper;
  std::unique_ptr<Helper> helper_;
};

}  // namespace lodglobe::detail
