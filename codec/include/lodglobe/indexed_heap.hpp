// A binary min-heap over vertex ids with updatable keys: one slot per vertex, so a cost refresh is
// a sift instead of a new entry (a lazy-deletion queue grows to ~40 stale entries per removal, and
// its cache misses dominated the builder's queue time). Keys compare by tier, cost, then order;
// remaining ties by the id, so the pop order is a pure function of the keys.
//
// Each slot holds its key beside its id (24 bytes): a sift compares the keys of neighbouring slots,
// which are then in the same cache lines, instead of following every id to a key array indexed by
// vertex (two scattered reads per level, a third of the builder's time spent in the queue's
// updates). It also takes 4 bytes less per vertex than ids, positions and a key array.
#pragma once
#include <cstdint>
#include <vector>

namespace lodglobe {

class IndexedHeap {
 public:
  struct Key {
    uint32_t tier;
    double cost;
    uint64_t order = 0;  // among equal costs (the builder's spatial order, or 0)
  };

  explicit IndexedHeap(size_t n) : pos_(n, kAbsent) {}

  bool empty() const { return heap_.empty(); }
  size_t size() const { return heap_.size(); }
  bool contains(uint32_t v) const { return pos_[v] != kAbsent; }
  uint32_t top() const { return heap_.front().v; }

  void set(uint32_t v, Key k) {
    const Slot s{k.cost, k.order, k.tier, v};
    if (pos_[v] == kAbsent) {
      pos_[v] = uint32_t(heap_.size());
      heap_.push_back(s);
      up(pos_[v]);
    } else {
      const uint32_t i = pos_[v];
      heap_[i] = s;
      up(i);
      down(pos_[v]);
    }
  }

  void erase(uint32_t v) {
    const uint32_t i = pos_[v];
    if (i == kAbsent) return;
    const Slot last = heap_.back();
    heap_.pop_back();
    pos_[v] = kAbsent;
    if (last.v == v) return;
    heap_[i] = last;
    pos_[last.v] = i;
    up(i);
    down(pos_[last.v]);
  }

  uint32_t pop() {
    const uint32_t v = heap_.front().v;
    erase(v);
    return v;
  }

 private:
  static constexpr uint32_t kAbsent = UINT32_MAX;
  // Key's fields and the id, ordered so that the slot has no padding (a Key member plus the id
  // would take 32 bytes).
  struct Slot {
    double cost;
    uint64_t order;
    uint32_t tier;
    uint32_t v;
  };
  static_assert(sizeof(Slot) == 24);
  static bool less(const Slot& a, const Slot& b) {
    if (a.tier != b.tier) return a.tier < b.tier;
    if (a.cost != b.cost) return a.cost < b.cost;
    if (a.order != b.order) return a.order < b.order;
    return a.v < b.v;
  }
  void up(uint32_t i) {
    const Slot s = heap_[i];
    while (i > 0) {
      const uint32_t p = (i - 1) / 2;
      if (!less(s, heap_[p])) break;
      heap_[i] = heap_[p];
      pos_[heap_[i].v] = i;
      i = p;
    }
    heap_[i] = s;
    pos_[s.v] = i;
  }
  void down(uint32_t i) {
    const uint32_t n = uint32_t(heap_.size());
    const Slot s = heap_[i];
    for (;;) {
      uint32_t c = 2 * i + 1;
      if (c >= n) break;
      if (c + 1 < n && less(heap_[c + 1], heap_[c])) ++c;
      if (!less(heap_[c], s)) break;
      heap_[i] = heap_[c];
      pos_[heap_[i].v] = i;
      i = c;
    }
    heap_[i] = s;
    pos_[s.v] = i;
  }

  std::vector<Slot> heap_;
  std::vector<uint32_t> pos_;
};

}  // namespace lodglobe
