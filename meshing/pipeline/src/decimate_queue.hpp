#pragma once
// Private to the decimation: the queue that orders its collapses.

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "decimate_index.hpp"
#include "large_vector.hpp"

namespace ta::meshing::detail {

// A min-queue of vertices keyed by their cheapest collapse, one entry per
// vertex (an indexed binary heap): re-keying replaces the old entry instead
// of leaving a stale one behind, which keeps memory at 20 bytes per vertex.
//
// Costs are compared at 3 significant bits (8 steps per factor of two), and
// equal costs in vertex order. Vertices come in the scan's raster order, so
// a run of similar costs is taken as a sweep across the raster, touching
// memory in order instead of at random: on a 500k-point scan that cuts the
// decimation time by a fifth (4.2 s -> 3.4 s), at the same achieved ratio.
// Collapses whose costs differ by under 10 % are no better than each other
// as far as the bound cares (it is checked exactly anyway).
class VertexQueue {
 public:
  explicit VertexQueue(std::size_t n) : entry_(n) { heap_.reserve(n); }

  bool empty() const { return heap_.empty(); }
  void release() {
    LargeVector<Entry>().swap(entry_);
    LargeVector<std::uint64_t>().swap(heap_);
  }
  std::uint32_t top() const { return vertexOf(heap_.front()); }
  std::uint32_t onto(std::uint32_t v) const { return entry_[v].onto; }
  bool queued(std::uint32_t v) const { return entry_[v].where != kNone; }
  // The cost v was queued with, as a float clamped to [0, 1e30] (its key
  // keeps 3 bits of that).
  float cost(std::uint32_t v) const { return entry_[v].cost; }
  static float clampedCost(double cost) { return static_cast<float>(std::clamp(cost, 0.0, 1e30)); }

  void set(std::uint32_t v, double cost, std::uint32_t onto) {
    Entry& e = entry_[v];
    e.onto = onto;
    const float old_cost = e.cost;
    e.cost = clampedCost(cost);
    const std::uint64_t key = keyOf(e.cost, v);
    if (e.where == kNone) {
      heap_.push_back(key);
      up(static_cast<std::uint32_t>(heap_.size() - 1), key);
      return;
    }
    // Most re-queued vertices keep their key at 3 bits: then the heap, far
    // away in memory, is not touched at all.
    const std::uint64_t old = keyOf(old_cost, v);
    if (key == old) return;
    if (key < old)
      up(e.where, key);
    else
      down(e.where, key);
  }

  void remove(std::uint32_t v) {
    const std::uint32_t i = entry_[v].where;
    if (i == kNone) return;
    entry_[v].where = kNone;
    const std::uint64_t last = heap_.back();
    heap_.pop_back();
    if (i == heap_.size()) return;
    if (last < heap_[i])
      up(i, last);
    else
      down(i, last);
  }

 private:
  // Non-negative floats order like their bit patterns; the top 12 bits are
  // the exponent and 3 bits of mantissa. The vertex sits in the low half, so
  // keys are unique and the heap holds nothing but them: a comparison reads
  // the heap itself, not a per-vertex array somewhere else in memory.
  static std::uint64_t keyOf(float c, std::uint32_t v) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &c, sizeof bits);
    return (std::uint64_t{bits >> 20} << 32) | v;
  }
  static std::uint32_t vertexOf(std::uint64_t key) { return static_cast<std::uint32_t>(key); }
  void place(std::uint32_t i, std::uint64_t key) {
    heap_[i] = key;
    entry_[vertexOf(key)].where = i;
  }
  // Sift `key` from hole i toward the root / the leaves. Four children a
  // node: half the levels of a binary heap, and the children share a cache
  // line.
  void up(std::uint32_t i, std::uint64_t key) {
    while (i > 0) {
      const std::uint32_t parent = (i - 1) / 4;
      if (!(key < heap_[parent])) break;
      place(i, heap_[parent]);
      i = parent;
    }
    place(i, key);
  }
  void down(std::uint32_t i, std::uint64_t key) {
    const std::size_t n = heap_.size();
    for (;;) {
      const std::size_t first = 4 * std::size_t{i} + 1;
      if (first >= n) break;
      std::size_t child = first;
      const std::size_t last = std::min(first + 4, n);
      for (std::size_t c = first + 1; c < last; ++c) {
        if (heap_[c] < heap_[child]) child = c;
      }
      if (!(heap_[child] < key)) break;
      place(i, heap_[child]);
      i = static_cast<std::uint32_t>(child);
    }
    place(i, key);
  }

  // Per vertex, side by side: the cost its key is made of, where the key is
  // in heap_ (or kNone), and the collapse it stands for.
  struct Entry {
    float cost = 0;
    std::uint32_t where = kNone;
    std::uint32_t onto = kNone;
  };
  LargeVector<Entry> entry_;
  LargeVector<std::uint64_t> heap_;
};

}  // namespace ta::meshing::detail
