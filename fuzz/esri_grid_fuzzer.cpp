// parseEsriAscii on any text: never crashes, never allocates more cells than
// the text can hold; a grid it reads is valid and writeEsriAscii gives it
// back bit for bit (esri_grid.hpp promises both).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/formats/esri_grid.hpp"

namespace {

bool sameBits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta::formats;
  const auto grid = parseEsriAscii(ta::fuzz::bytesOf(data, size));
  if (!grid.ok()) {
    TA_FUZZ_CHECK_NAMED(grid);
    return 0;
  }
  TA_FUZZ_CHECK(ta::validateDemGrid(*grid).ok());
  TA_FUZZ_CHECK(grid->heights_m.size() <= size / 2);
  const auto again = parseEsriAscii(writeEsriAscii(*grid));
  TA_FUZZ_CHECK(again.ok());
  TA_FUZZ_CHECK(again->ncols == grid->ncols && again->nrows == grid->nrows);
  TA_FUZZ_CHECK(sameBits(again->x0_m, grid->x0_m) && sameBits(again->y0_m, grid->y0_m));
  TA_FUZZ_CHECK(sameBits(again->cell_m, grid->cell_m));
  for (std::size_t i = 0; i < grid->heights_m.size(); ++i) {
    const float a = grid->heights_m[i], b = again->heights_m[i];
    TA_FUZZ_CHECK((std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0);
  }
  return 0;
}
