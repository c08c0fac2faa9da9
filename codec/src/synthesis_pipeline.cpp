#include "synthesis_pipeline.hpp"


#if !defined(__EMSCRIPTEN__)
#include <system_error>
#include <thread>
#endif

namespace lodglobe::detail {

namespace {

// Waits until `counter` differs from `seen`: a short spin first (a record takes a few
// microseconds, and a futex sleep and wake-up costs about as much on a VM), then a sleep.
uint32_t wait_change(const std::atomic<uint32_t>& counter, uint32_t seen) {
  for (int spin = 0; spin < 4096; ++spin) {
    const uint32_t now = counter.load(std::memory_order_acquire);
    if (now != seen) return now;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
  for (;;) {
#if !defined(__EMSCRIPTEN__)
    counter.wait(seen, std::memory_order_acquire);  // (no helper, and so no waiting, in WebAssembly)
#endif
    const uint32_t now = counter.load(std::memory_order_acquire);
    if (now != seen) return now;
  }
}

}  // namespace

bool SynthesisPipeline::Stage::run(SynthesisJob& job, Refiner* mesh, double* values) {
  if (mesh) {
    try {
      mesh->insert_topology(job.vertex, job.position, job.ring, job.coarse, job.stencil, job.ids);
    } catch (const RefineError&) {
      return false;  // the caller's mesh took the record, so only its gathering can fail here
    }
  }
  if (op.assemble(job.stencil, LocalOperator::Use::synthesis) != AssembleStatus::ok) return false;
  const int k = job.stencil.k;
  ac.resize(size_t(k));
  for (int i = 1; i <= k; ++i) ac[size_t(i - 1)] = values[job.ids[size_t(i)]];
  af.resize(size_t(k) + 1);
  op.synthesise_value(ac.data(), job.value_delta, af.data());
  for (int i = 0; i <= k; ++i) values[job.ids[size_t(i)]] = af[size_t(i)];
  for (const auto& [i, change] : job.corrections) values[job.ids[i]] += change;
  return true;
}

std::string SynthesisPipeline::failure_message(const SynthesisJob& job) {
  return "chunk " + std::to_string(job.chunk) + ", record " + std::to_string(job.record) + ": " +
         Refiner::degenerate_message(job.vertex);
}

struct SynthesisPipeline::Helper {
  std::unique_ptr<Refiner> mesh;  // helper_gathers: the decoder's mesh, some records behind
  Stage stage;
#if !defined(__EMSCRIPTEN__)
  std::thread thread;
#endif
};

SynthesisPipeline::SynthesisPipeline(Refiner& refiner, bool threaded, bool helper_gathers)
    : jobs_(kSlots), values_(refiner.value_storage()) {
#if !defined(__EMSCRIPTEN__)
  if (threaded) {
    helper_ = std::make_unique<Helper>();
    if (helper_gathers) helper_->mesh = std::make_unique<Refiner>(refiner.topology_copy());
    try {
      helper_->thread = std::thread([this] { helper_loop(); });
    } catch (const std::system_error&) {
      helper_.reset();  // no thread to be had: every job runs in submit()
    }
  }
#else
  (void)threaded;
  (void)helper_gathers;
#endif
}

SynthesisPipeline::~SynthesisPipeline() {
#if !defined(__EMSCRIPTEN__)
  if (!helper_) return;
  try {
    drain();
  } catch (const SynthesisFailure&) {
  }
  // Wake the helper with a change of the counter it waits on; it sees stop_ first.
  stop_.store(true, std::memory_order_relaxed);
  submitted_.fetch_add(1, std::memory_order_release);
  submitted_.notify_one();
  helper_->thread.join();
#endif
}

bool SynthesisPipeline::helper_gathers() const { return helper_ && helper_->mesh; }

SynthesisJob& SynthesisPipeline::next() {
  if (failed_.load(std::memory_order_acquire)) throw SynthesisFailure{failure_};
  const uint32_t i = submitted_.load(std::memory_order_relaxed);
  if (helper_) {
    uint32_t done = finished_.load(std::memory_order_acquire);
    while (i - done >= kSlots) done = wait_change(finished_, done);
  }
  return jobs_[i % kSlots];
}

void SynthesisPipeline::submit() {
  const uint32_t i = submitted_.load(std::memory_order_relaxed);
  if (!helper_) {
    if (!inline_stage_.run(jobs_[i % kSlots], nullptr, values_)) throw SynthesisFailure{failure_message(jobs_[i % kSlots])};
    return;
  }
  submitted_.store(i + 1, std::memory_order_release);
#if !defined(__EMSCRIPTEN__)
  submitted_.notify_one();
#endif
}

void SynthesisPipeline::drain() {
  if (helper_) {
    const uint32_t target = submitted_.load(std::memory_order_relaxed);
    uint32_t done = finished_.load(std::memory_order_acquire);
    while (done != target) done = wait_change(finished_, done);
  }
  if (failed_.load(std::memory_order_acquire)) throw SynthesisFailure{failure_};
}

void SynthesisPipeline::helper_loop() {
  uint32_t mine = 0, available = 0;
  for (;;) {
    if (mine == available) available = wait_change(submitted_, mine);
    if (stop_.load(std::memory_order_relaxed)) return;
    SynthesisJob& job = jobs_[mine % kSlots];
    if (!failed_.load(std::memory_order_relaxed) && !helper_->stage.run(job, helper_->mesh.get(), values_)) {
      failure_ = failure_message(job);
      failed_.store(true, std::memory_order_release);
    }
    ++mine;
    finished_.store(mine, std::memory_order_release);
#if !defined(__EMSCRIPTEN__)
    finished_.notify_one();
#endif
  }
}

}  // namespace lodglobe::detail
