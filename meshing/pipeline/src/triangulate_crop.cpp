// The crop: which points of a scan become angular points, and why the
// others did not (triangulate_steps.hpp).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "parallel_chunks.hpp"
#include "triangulate_steps.hpp"

namespace ta::meshing::detail {
namespace {

// Points per chunk of the crop, at least, when it runs on several threads.
constexpr std::size_t kMinCropChunk = 8192;

// Points [begin, end) of a cloud.
struct IndexRange {
  std::size_t begin = 0, end = 0;
};

// Points `range` of the cloud that are usable, appended in angular space;
// the dropped ones counted in `report`.
void cropPoints(const PointCloud& cloud, const CropParams& params, IndexRange range,
                AngularPoints& pts, TriangulationReport& report) {
  const std::size_t begin = range.begin, end = range.end;
  pts.source.reserve(end - begin);
  pts.azimuth_rad.reserve(end - begin);
  pts.elevation_rad.reserve(end - begin);
  for (std::size_t i = begin; i < end; ++i) {
    const Eigen::Vector3f& p = cloud.points_s[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      ++report.dropped_non_finite;
      continue;
    }
    const double x = p.x(), y = p.y(), z = p.z();
    const double horizontal = std::sqrt(x * x + y * y);
    const double range_m = std::sqrt(x * x + y * y + z * z);
    if (range_m < kZeroRangeM) {
      ++report.dropped_zero_range;
      continue;
    }
    if (range_m > params.max_range_m) {
      ++report.dropped_beyond_range;
      continue;
    }
    pts.source.push_back(static_cast<std::uint32_t>(i));
    pts.azimuth_rad.push_back(std::atan2(y, x));
    pts.elevation_rad.push_back(std::atan2(z, horizontal));
  }
}

// The chunks' points concatenated in order, and their drop counts summed
// into `report`.
AngularPoints concatenateChunks(std::vector<AngularPoints>& part,
                                const std::vector<TriangulationReport>& counts,
                                TriangulationReport& report) {
  AngularPoints pts;
  std::size_t total = 0;
  for (std::size_t c = 0; c < part.size(); ++c) {
    total += part[c].size();
    report.dropped_non_finite += counts[c].dropped_non_finite;
    report.dropped_zero_range += counts[c].dropped_zero_range;
    report.dropped_beyond_range += counts[c].dropped_beyond_range;
  }
  pts.source.reserve(total);
  pts.azimuth_rad.reserve(total);
  pts.elevation_rad.reserve(total);
  for (auto& c : part) {
    pts.source.insert(pts.source.end(), c.source.begin(), c.source.end());
    pts.azimuth_rad.insert(pts.azimuth_rad.end(), c.azimuth_rad.begin(), c.azimuth_rad.end());
    pts.elevation_rad.insert(pts.elevation_rad.end(), c.elevation_rad.begin(),
                             c.elevation_rad.end());
    c = {};
  }
  return pts;
}

}  // namespace

AngularPoints cropScan(const PointCloud& cloud, const CropParams& params, unsigned threads,
                       TriangulationReport& report) {
  // In chunks on the threads for a large scan, concatenated in order: the
  // same points as one pass.
  const std::size_t chunks =
      threads > 1 ? std::min<std::size_t>(threads, cloud.size() / kMinCropChunk) : 1;
  if (chunks <= 1) {
    AngularPoints pts;
    cropPoints(cloud, params, {0, cloud.size()}, pts, report);
    return pts;
  }
  std::vector<AngularPoints> part(chunks);
  std::vector<TriangulationReport> counts(chunks);
  forEachIndex(chunks, threads, [&](std::size_t c) {
    const IndexRange range{cloud.size() * c / chunks, cloud.size() * (c + 1) / chunks};
    cropPoints(cloud, params, range, part[c], counts[c]);
  });
  return concatenateChunks(part, counts, report);
}

std::string cropSummary(const TriangulationReport& r, double max_range_m) {
  char buf[256];
  std::snprintf(
      buf, sizeof(buf),
      "%zu of %zu input points usable (%zu non-finite, %zu at zero range, %zu beyond %g m, "
      "%zu merged as duplicates)",
      r.input_points - r.dropped_non_finite - r.dropped_zero_range - r.dropped_beyond_range -
          r.merged_duplicates,
      r.input_points, r.dropped_non_finite, r.dropped_zero_range, r.dropped_beyond_range,
      max_range_m, r.merged_duplicates);
  return buf;
}

}  // namespace ta::meshing::detail
