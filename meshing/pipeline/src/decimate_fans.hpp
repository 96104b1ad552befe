#pragma once
// Private to the decimation: the triangles around each vertex (its fan), as
// corners, and the helpers that read a corner.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "large_vector.hpp"
#include "ta/core/mesh.hpp"

namespace ta::meshing::detail {

// Fans hold corners, (triangle << 2) | slot: the slot of the triangle that
// holds the fan's vertex. A collapse writes u into v's slot, so a corner of
// v's fan moves to u's fan unchanged.
constexpr std::uint32_t triOf(std::uint32_t corner) {
  return corner >> 2;
}
constexpr std::uint32_t slotOf(std::uint32_t corner) {
  return corner & 3;
}
constexpr std::uint32_t nextSlot(std::uint32_t s) {
  return s == 2 ? 0 : s + 1;
}
constexpr std::uint32_t prevSlot(std::uint32_t s) {
  return s == 0 ? 2 : s - 1;
}

// The slot of t that holds v (its first, if t names v twice), or -1.
inline int cornerOf(const Triangle& t, std::uint32_t v) {
  return t[0] == v ? 0 : (t[1] == v ? 1 : (t[2] == v ? 2 : -1));
}

// Every vertex's corners in one array, each fan a slice with room to grow
// (contiguous in vertex order, so neighbours' fans sit side by side). A fan
// that outgrows its slice moves to the free end of the array with twice the
// room; when the array's free end runs out, the fans are laid out afresh in
// vertex order in the same array (each keeps its corners and their order),
// so the array is allocated once: collapses only shrink the mesh, so the
// fresh layout always fits in what the first one took.
class Fans {
 public:
  using Span = std::span<const std::uint32_t>;

  // `degree[v]`: the corners v starts with.
  explicit Fans(const std::vector<std::uint32_t>& degree);

  Span operator[](std::uint32_t v) const {
    const Slice& s = slices_[v];
    return {pool_.data() + s.off, s.size};
  }
  bool empty(std::uint32_t v) const { return slices_[v].size == 0; }
  std::size_t size(std::uint32_t v) const { return slices_[v].size; }
  // Room for `extra` more corners in v's fan, so pushes do not move the pool.
  void reserve(std::uint32_t v, std::size_t extra) {
    if (slices_[v].size + extra > slices_[v].cap) grow(v, extra);
  }
  void push(std::uint32_t v, std::uint32_t corner) {
    reserve(v, 1);
    Slice& s = slices_[v];
    pool_[s.off + s.size++] = corner;
  }
  // Removes the corner of triangle t, keeping the order of the others.
  void erase(std::uint32_t v, std::uint32_t t) {
    Slice& s = slices_[v];
    const auto begin = pool_.begin() + s.off;
    const auto end = begin + s.size;
    const auto it = std::find_if(begin, end, [t](std::uint32_t c) { return (c >> 2) == t; });
    if (it == end) return;
    std::copy(it + 1, end, it);
    --s.size;
  }
  void clear(std::uint32_t v) { slices_[v].size = 0; }
  // Frees the array (the fans are not used again).
  void release() {
    LargeVector<std::uint32_t>().swap(pool_);
    LargeVector<Slice>().swap(slices_);
  }

 private:
  static constexpr std::uint32_t kRoom = 4;  // spare corners a live fan gets

  // reserve's rare path, out of line (decimate_fans.cpp) so the common one
  // stays inlined.
  void grow(std::uint32_t v, std::size_t extra);

  // Lays the live fans out afresh in vertex order, each with kRoom spare, in
  // the same array. Fans that never moved still lie in vertex order below
  // region_: they shift left or right to their new places (leftward ones
  // first, in order, then rightward ones from the end, so none lands on one
  // not yet moved); those that moved past region_ go through a buffer of
  // their corners alone.
  void compact();

  struct Slice {
    std::uint32_t off, size, cap;
  };
  LargeVector<Slice> slices_;
  LargeVector<std::uint32_t> pool_;
  std::size_t region_ = 0;  // fans below this offset lie in vertex order; past it, fans that moved
};

}  // namespace ta::meshing::detail
