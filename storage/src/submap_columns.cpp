// The box and statistics columns of a submaps row (submap_columns.hpp).
#include "submap_columns.hpp"

#include "atlas_impl.hpp"

namespace ta::storage {
namespace {

// A scalar statistic: a double field of ScanStatistics in a REAL column.
template <double meshing::ScanStatistics::*kField>
constexpr StatisticsColumn scalar(const char* name) {
  return {name, [](Binder& b, const meshing::ScanStatistics& s) { b(s.*kField); },
          [](const Statement& st, int c, meshing::ScanStatistics& s) {
            s.*kField = st.columnDouble(c);
          }};
}

constexpr const char* kBoxColumns[] = {"min_x_m", "min_y_m", "min_z_m",
                                       "max_x_m", "max_y_m", "max_z_m"};

}  // namespace

const std::array<StatisticsColumn, 17> kStatisticsColumns = {{
    scalar<&meshing::ScanStatistics::effective_range_m>("effective_range_m"),
    scalar<&meshing::ScanStatistics::total_area_m2>("total_area_m2"),
    scalar<&meshing::ScanStatistics::projected_area_m2>("projected_area_m2"),
    scalar<&meshing::ScanStatistics::coverage_pct>("coverage_pct"),
    scalar<&meshing::ScanStatistics::coverage_max_range_pct>("coverage_max_range_pct"),
    scalar<&meshing::ScanStatistics::perimeter_m>("perimeter_m"),
    scalar<&meshing::ScanStatistics::max_elevation_m>("max_elevation_m"),
    scalar<&meshing::ScanStatistics::relief_m>("relief_m"),
    scalar<&meshing::ScanStatistics::mean_slope_deg>("mean_slope_deg"),
    scalar<&meshing::ScanStatistics::slope_std_deg>("slope_std_deg"),
    scalar<&meshing::ScanStatistics::mean_slope_area_deg>("mean_slope_area_deg"),
    scalar<&meshing::ScanStatistics::slope_std_area_deg>("slope_std_area_deg"),
    // One bin width for both histograms (the full-resolution one is built
    // with the final mesh's bins).
    {"slope_bin_deg",
     [](Binder& b, const meshing::ScanStatistics& s) { b(s.slope_histogram.bin_deg); },
     [](const Statement& st, int c, meshing::ScanStatistics& s) {
       s.slope_histogram.bin_deg = s.slope_histogram_full.bin_deg = st.columnDouble(c);
     }},
    {"slope_counts",
     [](Binder& b, const meshing::ScanStatistics& s) { b.blob(packU32(s.slope_histogram.counts)); },
     [](const Statement& st, int c, meshing::ScanStatistics& s) {
       s.slope_histogram.counts = unpackU32(st.columnBlob(c));
     }},
    {"slope_area_fraction",
     [](Binder& b, const meshing::ScanStatistics& s) {
       const auto& f = s.slope_histogram.area_fraction;
       b.blob(packF64(f.data(), f.size()));
     },
     [](const Statement& st, int c, meshing::ScanStatistics& s) {
       s.slope_histogram.area_fraction = unpackF64(st.columnBlob(c));
     }},
    {"slope_counts_full",
     [](Binder& b, const meshing::ScanStatistics& s) {
       b.blob(packU32(s.slope_histogram_full.counts));
     },
     [](const Statement& st, int c, meshing::ScanStatistics& s) {
       s.slope_histogram_full.counts = unpackU32(st.columnBlob(c));
     }},
    {"slope_area_fraction_full",
     [](Binder& b, const meshing::ScanStatistics& s) {
       const auto& f = s.slope_histogram_full.area_fraction;
       b.blob(packF64(f.data(), f.size()));
     },
     [](const Statement& st, int c, meshing::ScanStatistics& s) {
       s.slope_histogram_full.area_fraction = unpackF64(st.columnBlob(c));
     }},
}};

namespace {

// The box and statistics column names, each between prefix and suffix,
// joined by ", ".
std::string joinColumns(std::string_view prefix, std::string_view suffix) {
  std::string out;
  auto add = [&](const char* name) {
    if (!out.empty()) out += ", ";
    out.append(prefix).append(name).append(suffix);
  };
  for (const char* name : kBoxColumns) add(name);
  for (const auto& column : kStatisticsColumns) add(column.name);
  return out;
}

}  // namespace

std::string boxAndStatisticsColumns(std::string_view prefix) {
  return joinColumns(prefix, "");
}

std::string boxAndStatisticsSet() {
  return joinColumns("", " = ?");
}

void bindBoxAndStatistics(Binder& b, const Box3& box, const meshing::ScanStatistics& s) {
  b(box.min_m.x())(box.min_m.y())(box.min_m.z())(box.max_m.x())(box.max_m.y())(box.max_m.z());
  for (const auto& column : kStatisticsColumns) column.bind(b, s);
}

void readBoxAndStatistics(const Statement& st, int first, Box3& box, meshing::ScanStatistics& s) {
  box.min_m = {st.columnDouble(first), st.columnDouble(first + 1), st.columnDouble(first + 2)};
  box.max_m = {st.columnDouble(first + 3), st.columnDouble(first + 4), st.columnDouble(first + 5)};
  int c = first + 6;
  for (const auto& column : kStatisticsColumns) column.read(st, c++, s);
}

}  // namespace ta::storage
