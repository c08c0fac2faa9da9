// The builder's priority queue against an independent reference: a std::set ordered by the same
// (tier, cost, order, id) rule, driven by the same seeded sequence of inserts, key changes (up and
// down), erasures and pops, including equal costs and the tiers the locks use.
#include <catch2/catch.hpp>

#include <cstdint>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "lodglobe/indexed_heap.hpp"

using namespace lodglobe;

namespace {
using Ref = std::tuple<uint32_t, double, uint64_t, uint32_t>;  // tier, cost, order, id
}

TEST_CASE("indexed heap: pops in (tier, cost, order, id) order through updates and erasures", "[heap]") {
  constexpr uint32_t n = 500;
  IndexedHeap heap(n);
  std::set<Ref> ref;
  std::vector<IndexedHeap::Key> key(n);
  std::vector<bool> in(n, false);
  std::mt19937_64 rng(7);
  auto random_key = [&] {
    // Few distinct costs and orders: ties are the common case, as in the builder's bins.
    return IndexedHeap::Key{uint32_t(rng() % 3 == 0), double(rng() % 40) * 0.25, rng() % 5};
  };
  auto erase_ref = [&](uint32_t v) { ref.erase(Ref{key[v].tier, key[v].cost, key[v].order, v}); };
  size_t pops = 0;
  for (int step = 0; step < 20000; ++step) {
    const uint32_t v = uint32_t(rng() % n);
    switch (rng() % 4) {
      case 0:
      case 1: {  // insert or change the key (up or down)
        if (in[v]) erase_ref(v);
        key[v] = random_key();
        heap.set(v, key[v]);
        ref.insert(Ref{key[v].tier, key[v].cost, key[v].order, v});
        in[v] = true;
        break;
      }
      case 2:  // erase (a no-op when absent)
        heap.erase(v);
        if (in[v]) erase_ref(v);
        in[v] = false;
        break;
      default:  // pop the minimum
        if (ref.empty()) {
          REQUIRE(heap.empty());
          break;
        }
        REQUIRE(heap.top() == std::get<3>(*ref.begin()));
        const uint32_t got = heap.pop();
        REQUIRE(got == std::get<3>(*ref.begin()));
        ref.erase(ref.begin());
        in[got] = false;
        ++pops;
    }
    REQUIRE(heap.size() == ref.size());
    REQUIRE(heap.contains(v) == bool(in[v]));
  }
  CHECK(pops > 3000);
  // Drain: the rest comes out in order too.
  while (!ref.empty()) {
    REQUIRE(heap.pop() == std::get<3>(*ref.begin()));
    ref.erase(ref.begin());
  }
  CHECK(heap.empty());
}
