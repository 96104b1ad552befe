// The sites' insertion order (triangulate_delaunay.hpp): a BRIO with each
// round in Morton order, by a radix sort of the codes.

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "triangulate_sites.hpp"

namespace ta::meshing::detail {
namespace {

// The 8 bits of each index spread to the even bits.
constexpr std::array<std::uint16_t, 256> kSpread8 = [] {
  std::array<std::uint16_t, 256> t{};
  for (std::uint32_t x = 0; x < 256; ++x) {
    for (int bit = 0; bit < 8; ++bit)
      t[x] = static_cast<std::uint16_t>(t[x] | (((x >> bit) & 1u) << (2 * bit)));
  }
  return t;
}();

// Spreads the 16 bits of x to the even bits of the result.
std::uint32_t spreadBits(std::uint32_t x) {
  return kSpread8[x & 0xFFu] | static_cast<std::uint32_t>(kSpread8[x >> 8]) << 16;
}

// What sortByCode sorts by and works in: each site's code, a scratch of one
// key per site, and the two digits' counts (2^16 each).
struct RadixBuffers {
  const std::uint32_t* codes;
  std::uint64_t* scratch;
  std::vector<std::uint32_t>& low;
  std::vector<std::uint32_t>& high;
};

// Sorts order[begin, end) (site indices) by codes[site], stably, as two
// LSD radix passes of 16 bits; under 4096 sites, by (code, site). Both
// digits are counted in one pass, and the keys (code << 32 | site) live only
// in `scratch`, between the passes.
void sortByCode(std::vector<std::uint32_t>& order, std::size_t begin, std::size_t end,
                const RadixBuffers& buffers) {
  const std::uint32_t* codes = buffers.codes;
  std::uint64_t* scratch = buffers.scratch;
  std::vector<std::uint32_t>& low = buffers.low;
  std::vector<std::uint32_t>& high = buffers.high;
  std::uint32_t* sites = order.data() + begin;
  const std::size_t n = end - begin;
  const auto key = [&](std::uint32_t site) {
    return static_cast<std::uint64_t>(codes[site]) << 32 | site;
  };
  if (n < 4096) {
    for (std::size_t i = 0; i < n; ++i) scratch[i] = key(sites[i]);
    std::sort(scratch, scratch + n);
    for (std::size_t i = 0; i < n; ++i) sites[i] = static_cast<std::uint32_t>(scratch[i]);
    return;
  }
  std::fill(low.begin(), low.end(), 0u);
  std::fill(high.begin(), high.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t code = codes[sites[i]];
    ++low[code & 0xFFFFu];
    ++high[code >> 16];
  }
  std::uint32_t low_sum = 0, high_sum = 0;
  for (std::size_t d = 0; d < low.size(); ++d) {
    low_sum += std::exchange(low[d], low_sum);
    high_sum += std::exchange(high[d], high_sum);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t k = key(sites[i]);
    scratch[low[(k >> 32) & 0xFFFFu]++] = k;
  }
  for (std::size_t i = 0; i < n; ++i)
    sites[high[scratch[i] >> 48]++] = static_cast<std::uint32_t>(scratch[i]);
}

}  // namespace

std::vector<std::uint32_t> insertionOrder(const std::vector<Point2>& sites) {
  const std::size_t n = sites.size();
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;  // fixed seed: the same order every run
  for (std::size_t i = n; i > 1; --i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    std::swap(order[i - 1], order[static_cast<std::size_t>(((state >> 32) * i) >> 32)]);
  }

  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Point2& p : sites) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  const double scale = 65535.0 / std::max({x1 - x0, y1 - y0, 1e-300});
  // Each site's code once, reading the sites in their order rather than
  // the shuffle's (4 bytes a site looked up at random, not 16). Both
  // buffers are written before they are read: not zeroed first.
  const auto codes = std::make_unique_for_overwrite<std::uint32_t[]>(n);
  const auto scratch = std::make_unique_for_overwrite<std::uint64_t[]>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto qx = static_cast<std::uint32_t>(std::min(65535.0, (sites[i].x() - x0) * scale));
    const auto qy = static_cast<std::uint32_t>(std::min(65535.0, (sites[i].y() - y0) * scale));
    codes[i] = spreadBits(qx) | (spreadBits(qy) << 1);
  }
  std::vector<std::uint32_t> low(1u << 16), high(1u << 16);
  const RadixBuffers buffers{codes.get(), scratch.get(), low, high};
  std::size_t end = n;
  for (; end > 64; end /= 4) sortByCode(order, end / 4, end, buffers);
  sortByCode(order, 0, end, buffers);
  return order;
}

}  // namespace ta::meshing::detail
