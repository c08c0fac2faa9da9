// The faces around each vertex of the refiner's mesh, one 64-byte cache line per vertex.
//
// Why: a record's stencil touches some 20 vertices and 70 faces scattered over the whole mesh (the
// greedy order jumps around the globe), so refinement is bound by memory latency. With a list per
// vertex in its own heap block, walking a vertex's faces cost two misses (the vector, then its
// block) and an allocation whenever it grew; here it costs one. The rare vertex with more than
// kInline faces spills its list to the heap. Order within a list is not kept (removal swaps the last
// entry in): nothing that reads it depends on the order.
#pragma once
#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "lodglobe/huge_pages.hpp"

namespace lodglobe {

class VertexFaces {
 public:
  static constexpr uint32_t kInline = 15;

  explicit VertexFaces(size_t vertices = 0) : lines_(vertices) {}

  void resize(size_t vertices) { lines_.resize(vertices); }
  void reserve(size_t vertices) { reserve_huge_pages(lines_, vertices); }

  std::span<const uint32_t> of(uint32_t v) const {
    const Line& l = lines_[v];
    if (l.count != kSpilled) return {l.f, l.count};
    const std::vector<uint32_t>& s = spill_[l.f[0]];
    return {s.data(), s.size()};
  }

  void add(uint32_t v, uint32_t face) {
    Line& l = lines_[v];
    if (l.count < kInline) {
      l.f[l.count++] = face;
      return;
    }
    if (l.count == kInline) {  // spill: the list moves to the heap for good
      std::vector<uint32_t> s(l.f, l.f + kInline);
      uint32_t slot;
      if (!free_spill_.empty()) {
        slot = free_spill_.back();
        free_spill_.pop_back();
        spill_[slot] = std::move(s);
      } else {
        slot = uint32_t(spill_.size());
        spill_.push_back(std::move(s));
      }
      l.count = kSpilled;
      l.f[0] = slot;
    }
    spill_[l.f[0]].push_back(face);
  }

  // Removes one occurrence of `face` (which must be present).
  void remove(uint32_t v, uint32_t face) {
    Line& l = lines_[v];
    if (l.count != kSpilled) {
      uint32_t* end = l.f + l.count;
      uint32_t* it = std::find(l.f, end, face);
      *it = *(end - 1);
      --l.count;
      return;
    }
    std::vector<uint32_t>& s = spill_[l.f[0]];
    auto it = std::find(s.begin(), s.end(), face);
    *it = s.back();
    s.pop_back();
    if (s.size() <= kInline) {  // back inline
      const uint32_t slot = l.f[0];
      l.count = uint32_t(s.size());
      std::copy(s.begin(), s.end(), l.f);
      std::vector<uint32_t>().swap(spill_[slot]);
      free_spill_.push_back(slot);
    }
  }

  // A hint that v's faces are needed soon (they are one line).
  void prefetch(uint32_t v) const { __builtin_prefetch(&lines_[v]); }

 private:
  static constexpr uint32_t kSpilled = UINT32_MAX;
  struct alignas(64) Line {
    uint32_t count = 0;
    uint32_t f[kInline];
  };
  std::vector<Line> lines_;
  std::vector<std::vector<uint32_t>> spill_;
  std::vector<uint32_t> free_spill_;
};

}  // namespace lodglobe
