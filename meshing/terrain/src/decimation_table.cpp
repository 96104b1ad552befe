#include "ta/terrain/decimation_table.hpp"

#include <algorithm>
#include <cmath>

namespace ta::terrain {
namespace {

double mean(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x;
  return v.empty() ? 0 : s / static_cast<double>(v.size());
}

double stddev(const std::vector<double>& v) {
  const double m = mean(v);
  double s = 0;
  for (const double x : v) s += (x - m) * (x - m);
  return v.empty() ? 0 : std::sqrt(s / static_cast<double>(v.size()));
}

void accumulate(std::vector<std::uint64_t>& into, const std::vector<std::uint32_t>& counts) {
  if (into.size() < counts.size()) into.resize(counts.size(), 0);
  for (std::size_t i = 0; i < counts.size(); ++i) into[i] += counts[i];
}

}  // namespace

void DecimationTableBuilder::add(double target_ratio, const meshing::MeshedScan& meshed) {
  Samples& s = by_target_[target_ratio];
  const auto& d = meshed.report.decimation;
  s.points_before.push_back(static_cast<double>(d.vertices_before));
  s.triangles_before.push_back(static_cast<double>(d.triangles_before));
  s.points_after.push_back(static_cast<double>(d.vertices_after));
  s.triangles_after.push_back(static_cast<double>(d.triangles_after));
  s.ratio.push_back(d.achieved_ratio);
  s.error.push_back(d.measured_max_error_m);
  accumulate(s.slope, meshed.statistics.slope_histogram.counts);
  accumulate(s.slope_full, meshed.statistics.slope_histogram_full.counts);
  s.bin_deg = meshed.statistics.slope_histogram.bin_deg;
}

DecimationTable DecimationTableBuilder::table() const {
  DecimationTable t;
  if (by_target_.empty()) return t;
  const Samples& first = by_target_.begin()->second;
  t.scans = first.points_before.size();
  t.avg_points_full = mean(first.points_before);
  t.avg_triangles_full = mean(first.triangles_before);
  t.slope_bin_deg = first.bin_deg;
  t.slope_counts_full = first.slope_full;
  for (const auto& [target, s] : by_target_) {
    DecimationColumn c;
    c.target_ratio = target;
    c.scans = s.points_after.size();
    c.avg_points = mean(s.points_after);
    c.avg_triangles = mean(s.triangles_after);
    c.avg_ratio = mean(s.ratio);
    c.std_ratio = stddev(s.ratio);
    c.max_error_m = s.error.empty() ? 0 : *std::max_element(s.error.begin(), s.error.end());
    c.slope_counts = s.slope;
    t.columns.push_back(std::move(c));
  }
  return t;
}

std::vector<double> shares(const std::vector<std::uint64_t>& counts) {
  std::uint64_t total = 0;
  for (const auto c : counts) total += c;
  std::vector<double> out(counts.size(), 0.0);
  if (total == 0) return out;
  for (std::size_t i = 0; i < counts.size(); ++i)
    out[i] = static_cast<double>(counts[i]) / static_cast<double>(total);
  return out;
}

}  // namespace ta::terrain
