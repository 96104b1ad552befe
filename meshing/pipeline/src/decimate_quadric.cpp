#include "decimate_quadric.hpp"

#include <utility>

namespace ta::meshing::detail {

void QuadricTable::assign(const std::vector<std::uint8_t>& live, LargeVector<Quadric> quadrics) {
  words_.assign((live.size() + 63) / 64, 0);
  ranks_.assign(words_.size(), 0);
  for (std::size_t v = 0; v < live.size(); ++v)
    words_[v / 64] |= std::uint64_t{live[v] != 0} << (v % 64);
  std::uint32_t rank = 0;
  for (std::size_t w = 0; w < words_.size(); ++w) {
    ranks_[w] = rank;
    rank += static_cast<std::uint32_t>(__builtin_popcountll(words_[w]));
  }
  assert(rank == quadrics.size());
  quadrics_ = std::move(quadrics);
}

}  // namespace ta::meshing::detail
