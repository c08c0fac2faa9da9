// LODGLOBE_TEST_SMALL=1 (set by `make test-asan`): the few unit tests that take many seconds even
// in Release run at a smaller size, because ASan + UBSan at -O1 make them ~10x slower. The normal
// run (make test's main ctest) keeps the full sizes.
#pragma once
#include <cstdlib>
#include <cstring>

namespace lodglobe::testing {

inline bool small_test_sizes() {
  const char* s = std::getenv("LODGLOBE_TEST_SMALL");
  return s && *s && std::strcmp(s, "0") != 0;
}

}  // namespace lodglobe::testing
