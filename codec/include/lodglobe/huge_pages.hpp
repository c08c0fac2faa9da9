// Large arrays that a decoder fills as it goes: asking Linux to back them with 2 MiB pages.
//
// Why: the first touch of a 4 KiB page costs ~9 us on the VMs this runs on (tests/bench/README.md);
// a level-8 decoder touches some 150 MB of new storage (the lattice, the refiner's mesh), i.e.
// ~40,000 page faults, a tenth of its time. With transparent huge pages in `madvise` mode (Debian's
// default) a region marked MADV_HUGEPAGE faults in 2 MiB at a time. Only the 2 MiB-aligned
// interior of an allocation is marked, so nothing outside it changes; the advice is ignored where
// THP is off, and compiled out elsewhere (WebAssembly has no pages to advise). Memory use is
// unchanged for arrays that are filled anyway: use it for those, not for sparse reservations.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#if defined(__linux__) && !defined(__EMSCRIPTEN__)
#include <sys/mman.h>
#endif

namespace lodglobe {

inline void advise_huge_pages([[maybe_unused]] const void* data, [[maybe_unused]] size_t bytes) {
#if defined(__linux__) && !defined(__EMSCRIPTEN__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kHuge - 1);
  // Advice only: a failure (THP compiled out of the kernel) leaves ordinary pages.
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

// v.reserve(n), the new storage advised before anything is written to it (call before the
// resize/assign/push_back that fills it).
template <class T>
void reserve_huge_pages(std::vector<T>& v, size_t n) {
  if (n <= v.capacity()) return;
  v.reserve(n);
  advise_huge_pages(v.data(), v.capacity() * sizeof(T));
}

}  // namespace lodglobe
