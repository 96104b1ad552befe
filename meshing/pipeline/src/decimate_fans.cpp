#include "decimate_fans.hpp"

namespace ta::meshing::detail {

Fans::Fans(const std::vector<std::uint32_t>& degree) : slices_(degree.size()) {
  std::size_t off = 0;
  for (std::size_t v = 0; v < degree.size(); ++v) {
    const std::uint32_t cap = degree[v] > 0 ? degree[v] + kRoom : 0;
    slices_[v] = {static_cast<std::uint32_t>(off), 0, cap};
    off += cap;
  }
  // A quarter spare for fans that move; compact() reclaims what they leave.
  // (Half spare costs ~16 bytes a point more at peak, once the moves have
  // touched it, for under 1 % fewer instructions.)
  pool_.reserve(off + off / 4 + 64);
  pool_.resize(off);
  region_ = off;
}

void Fans::grow(std::uint32_t v, std::size_t extra) {
  Slice& s = slices_[v];
  const auto cap =
      static_cast<std::uint32_t>(std::max<std::size_t>(2 * std::size_t{s.cap}, s.size + extra));
  if (pool_.size() + cap > pool_.capacity()) {
    compact();
    if (s.size + extra <= s.cap) return;
    // Only a tiny mesh can still lack the room: then the array grows.
    if (pool_.size() + cap > pool_.capacity()) pool_.reserve(2 * (pool_.size() + cap));
  }
  const std::size_t off = pool_.size();
  pool_.resize(off + cap);
  std::copy_n(pool_.begin() + s.off, s.size, pool_.begin() + static_cast<std::ptrdiff_t>(off));
  s.off = static_cast<std::uint32_t>(off);
  s.cap = cap;
}

void Fans::compact() {
  std::size_t total = 0;
  std::vector<std::uint32_t> moved;  // corners of the fans past region_, in vertex order
  for (std::uint32_t w = 0; w < slices_.size(); ++w) {
    const Slice& s = slices_[w];
    if (s.size == 0) continue;
    total += s.size + kRoom;
    if (s.off >= region_)
      moved.insert(moved.end(), pool_.begin() + s.off, pool_.begin() + s.off + s.size);
  }
  if (total > pool_.size()) pool_.resize(total);
  std::size_t at = 0;
  for (std::uint32_t w = 0; w < slices_.size(); ++w) {
    Slice& s = slices_[w];
    if (s.size == 0) continue;
    if (s.off < region_ && at <= s.off) {
      std::copy_n(pool_.begin() + s.off, s.size, pool_.begin() + static_cast<std::ptrdiff_t>(at));
      s.off = static_cast<std::uint32_t>(at);
    }
    at += s.size + kRoom;
  }
  for (std::uint32_t w = static_cast<std::uint32_t>(slices_.size()); w-- > 0;) {
    Slice& s = slices_[w];
    if (s.size == 0) continue;
    at -= s.size + kRoom;
    if (s.off < region_ && at > s.off) {
      std::copy_backward(pool_.begin() + s.off, pool_.begin() + s.off + s.size,
                         pool_.begin() + static_cast<std::ptrdiff_t>(at + s.size));
      s.off = static_cast<std::uint32_t>(at);
    }
  }
  std::size_t from = 0;
  for (std::uint32_t w = 0; w < slices_.size(); ++w) {
    Slice& s = slices_[w];
    if (s.size == 0) {
      s = {0, 0, 0};
      continue;
    }
    if (s.off >= region_) {
      std::copy_n(moved.begin() + static_cast<std::ptrdiff_t>(from), s.size,
                  pool_.begin() + static_cast<std::ptrdiff_t>(at));
      from += s.size;
      s.off = static_cast<std::uint32_t>(at);
    }
    s.cap = s.size + kRoom;
    at += s.cap;
  }
  pool_.resize(total);
  region_ = total;
}

}  // namespace ta::meshing::detail
