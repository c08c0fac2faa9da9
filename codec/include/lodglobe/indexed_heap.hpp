// A binary min-heap over vertex ids with updatable keys: one slot per vertex, so a cost refresh is
// a sift instead of a new entry (a lazy-deletion queue grows to ~40 stale entries per removal, and
// its cache misses dominated the builder's queue time). Keys compare by tier, cost, then order;
// remaining ties by the id, so the pop order is a pure function of the keys.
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

  explicit IndexedHeap(size_t n) : pos_(n, kAbsent), keys_(n) {}

  bool empty() const { return heap_.empty(); }
  size_t size() const { return heap_.size(); }
  bool contains(uint32_t v) const { return pos_[v] != kAbsent; }
  uint32_t top() const { return heap_.front(); }

  void set(uint32_t v, Key k) {
    keys_[v] = k;
    if (pos_[v] == kAbsent) {
      pos_[v] = uint32_t(heap_.size());
      heap_.push_back(v);
      up(pos_[v]);
    } else {
      const uint32_t i = pos_[v];
      up(i);
      down(pos_[v]);
    }
  }

  void erase(uint32_t v) {
    const uint32_t i = pos_[v];
    if (i == kAbsent) return;
    const uint32_t last = heap_.back();
    heap_.pop_back();
    pos_[v] = kAbsent;
    if (last == v) return;
    heap_[i] = last;
    pos_[last] = i;
    up(i);
    down(pos_[last]);
  }

  uint32_t pop() {
    const uint32_t v = heap_.front();
    erase(v);
    return v;
  }

 private:
  static constexpr uint32_t kAbsent = UINT32_MAX;
  bool less(uint32_t a, uint32_t b) const {
    const Key &ka = keys_[a], &kb = keys_[b];
    if (ka.tier != kb.tier) return ka.tier < kb.tier;
    if (ka.cost != kb.cost) return ka.cost < kb.cost;
    if (ka.order != kb.order) return ka.order < kb.order;
    return a < b;
  }
  void up(uint32_t i) {
    const uint32_t v = heap_[i];
    while (i > 0) {
      const uint32_t p = (i - 1) / 2;
      if (!less(v, heap_[p])) break;
      heap_[i] = heap_[p];
      pos_[heap_[i]] = i;
      i = p;
    }
    heap_[i] = v;
    pos_[v] = i;
  }
  void down(uint32_t i) {
    const uint32_t n = uint32_t(heap_.size());
    const uint32_t v = heap_[i];
    for (;;) {
      uint32_t c = 2 * i + 1;
      if (c >= n) break;
      if (c + 1 < n && less(heap_[c + 1], heap_[c])) ++c;
      if (!less(heap_[c], v)) break;
      heap_[i] = heap_[c];
      pos_[heap_[i]] = i;
      i = c;
    }
    heap_[i] = v;
    pos_[v] = i;
  }

  std::vector<uint32_t> heap_, pos_;
  std::vector<Key> keys_;
};

}  // namespace lodglobe
