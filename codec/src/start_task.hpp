// A task on a thread of its own when one can be had, otherwise run by whoever waits for it: what
// the glb parts and a decoder's restore use to do two things at once without failing a request
// when a process limit refuses a thread. Native builds only (the WebAssembly build has no threads).
// Internal to codec/src.
#pragma once
#include <future>
#include <system_error>
#include <type_traits>
#include <utility>

namespace lodglobe::detail {

template <class F>
std::future<std::invoke_result_t<F>> start_task(F f) {
  try {
    return std::async(std::launch::async, f);
  } catch (const std::system_error&) {
    return std::async(std::launch::deferred, std::move(f));
  }
}

}  // namespace lodglobe::detail
