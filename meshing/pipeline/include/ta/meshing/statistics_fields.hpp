#pragma once
// The scalar fields of ScanStatistics, declared once: every writer of the
// statistics (the `atlas mesh --stats` JSON, the HTTP API's JSON, the OGC
// API - Features properties, the stats CSV) loops over this table instead of
// spelling the fields out, and the API's tests hold api/openapi.json to it.
// The histograms are not scalars; each writer writes them itself.
//
// Adding a statistic: add the field to ScanStatistics and a row here, in the
// struct's order (the JSON writers emit the rows in this order).

#include <cstddef>
#include <iterator>
#include <string_view>

#include "ta/meshing/statistics.hpp"

namespace ta::meshing {

struct StatisticField {
  std::string_view name;           // C++ field, JSON key and SQL column, one spelling
  double ScanStatistics::*member;  // the field itself
  std::string_view unit;           // "m", "m2", "%" or "deg"
  std::string_view description;    // one line, after DESIGN.md's table
};

inline constexpr StatisticField kStatisticFields[] = {
    {"effective_range_m", &ScanStatistics::effective_range_m, "m",
     "depth of field: the largest sensor-to-point distance once the 100 farthest retained points "
     "are dropped"},
    {"total_area_m2", &ScanStatistics::total_area_m2, "m2", "sum of the 3D triangle areas"},
    {"projected_area_m2", &ScanStatistics::projected_area_m2, "m2",
     "sum of the triangle areas projected on the site xy plane"},
    {"coverage_pct", &ScanStatistics::coverage_pct, "%",
     "share of the viewable sector the mesh covers seen from above, x100: the area of the union "
     "of the triangles' xy projections inside the sector (apex at the sensor, centred on its "
     "heading, opening the horizontal field of view, radius effective_range_m) over the sector's "
     "area; at most 100"},
    {"coverage_max_range_pct", &ScanStatistics::coverage_max_range_pct, "%",
     "the same as coverage_pct in the sector of radius the sensor's max range"},
    {"perimeter_m", &ScanStatistics::perimeter_m, "m",
     "total length of the boundary edges: outer boundary plus holes and shadows"},
    {"max_elevation_m", &ScanStatistics::max_elevation_m, "m",
     "highest vertex z above the rover's ground (sensor z minus mast height)"},
    {"relief_m", &ScanStatistics::relief_m, "m", "highest minus lowest vertex z"},
    {"mean_slope_deg", &ScanStatistics::mean_slope_deg, "deg",
     "mean triangle slope (the angle between its unit normal and +z, in [0, 90]), "
     "count-weighted"},
    {"slope_std_deg", &ScanStatistics::slope_std_deg, "deg",
     "standard deviation of the triangle slope, count-weighted"},
    {"mean_slope_area_deg", &ScanStatistics::mean_slope_area_deg, "deg",
     "mean triangle slope, area-weighted"},
    {"slope_std_area_deg", &ScanStatistics::slope_std_area_deg, "deg",
     "standard deviation of the triangle slope, area-weighted"},
};

// A scalar added to ScanStatistics without a row above stops the build here.
static_assert(sizeof(ScanStatistics) ==
                  std::size(kStatisticFields) * sizeof(double) + 2 * sizeof(SlopeHistogram),
              "every double of ScanStatistics needs a row in kStatisticFields");

inline constexpr std::size_t kNoStatisticField = static_cast<std::size_t>(-1);

// The index in kStatisticFields of the row called `name`, or
// kNoStatisticField; constexpr, so a writer that picks a subset by name can
// static_assert that each name exists. An index rather than a pointer: GCC
// with AddressSanitizer cannot compare a global's address in a constant
// expression.
constexpr std::size_t statisticFieldIndex(std::string_view name) {
  for (std::size_t i = 0; i < std::size(kStatisticFields); ++i) {
    if (kStatisticFields[i].name == name) return i;
  }
  return kNoStatisticField;
}

}  // namespace ta::meshing
