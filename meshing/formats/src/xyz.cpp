// XYZ/CSV point text and the CSA Mars emulation terrain dataset's `.gt` pose.
//
// Reading choices:
// - Runs of separators (spaces, tabs, commas) count as one, so "1,,2,3" is
//   three numbers; there are no empty CSV fields.
// - The first content line is a header when none of its tokens is a number;
//   a line mixing names and numbers is an error.
// - Only the first four columns are parsed; later ones may hold anything.
// - Every data line has the column count (3, or 4+ with intensity) of the
//   first data line.
// - Text with no data line (empty, comments, a header only) is an error
//   "no points", unlike a PLY that declares zero vertices.

#include "ta/formats/xyz.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "ta/core/bounds.hpp"
#include "ta/formats/text_scan.hpp"

namespace ta::formats {
namespace {

using text::showText;

std::string lineWhere(std::string_view stage, std::size_t line_no) {
  return std::string(stage) + ": line " + std::to_string(line_no);
}

std::string formatNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3g", v);
  return buf;
}

bool isHeaderLine(std::string_view content) {
  for (std::string_view t = text::nextToken(content, text::isSpaceOrComma); !t.empty();
       t = text::nextToken(content, text::isSpaceOrComma)) {
    double ignored = 0;
    if (text::parseReal(t, ignored)) return false;
  }
  return true;
}

}  // namespace

Result<PointCloud> readXyz(std::string_view text) {
  PointCloud cloud;
  // Bounded by the input itself, so safe to reserve.
  cloud.points_s.reserve(static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1);
  text::LineCursor cursor(text);
  std::string_view line;
  bool seen_content = false;
  std::size_t columns = 0;  // 3 or 4, fixed by the first data line
  std::size_t first_data_line = 0;
  while (cursor.next(line)) {
    const std::size_t line_no = cursor.lineNo();
    const std::string_view content = text::stripComment(line);
    std::string_view rest = content;
    std::string_view tokens[4];
    std::size_t n = 0;
    while (n < 4) {
      const std::string_view t = text::nextToken(rest, text::isSpaceOrComma);
      if (t.empty()) break;
      tokens[n++] = t;
    }
    if (n == 0) continue;
    if (!seen_content) {
      seen_content = true;
      if (isHeaderLine(content)) continue;
    }
    float values[4] = {0, 0, 0, 0};
    for (std::size_t k = 0; k < n; ++k) {
      if (!text::parseReal(tokens[k], values[k])) {
        return Error::invalid(lineWhere("xyz", line_no), showText(tokens[k]) + " is not a number");
      }
    }
    if (n < 3) {
      return Error::invalid(lineWhere("xyz", line_no), "line has " + std::to_string(n) + " number" +
                                                           (n == 1 ? "" : "s") + ", need x y z");
    }
    if (columns == 0) {
      columns = n;
      first_data_line = line_no;
    } else if (n != columns) {
      return Error::invalid(
          lineWhere("xyz", line_no),
          columns == 4
              ? "no intensity column, but line " + std::to_string(first_data_line) + " has one"
              : "intensity column, but line " + std::to_string(first_data_line) + " has none");
    }
    cloud.points_s.emplace_back(values[0], values[1], values[2]);
    if (columns == 4) cloud.intensity.push_back(values[3]);
  }
  if (cloud.points_s.empty()) return Error::invalid("xyz", "no points");
  return cloud;
}

std::string writeXyz(const PointCloud& cloud) {
  assert(cloud.intensity.empty() || cloud.intensity.size() == cloud.points_s.size());
  const bool with_intensity =
      cloud.hasIntensity() && cloud.intensity.size() == cloud.points_s.size();
  std::string out;
  text::appendPointLines(out, cloud, with_intensity);
  return out;
}

Result<Pose> readCsaPose(std::string_view text) {
  constexpr std::size_t kCount = 16;
  double values[kCount] = {};
  std::size_t lines[kCount] = {};
  std::size_t n = 0;
  text::LineCursor cursor(text);
  std::string_view line;
  while (cursor.next(line)) {
    std::string_view rest = text::stripComment(line);
    for (std::string_view t = text::nextToken(rest, text::isSpaceOrComma); !t.empty();
         t = text::nextToken(rest, text::isSpaceOrComma)) {
      if (n == kCount) {
        return Error::invalid(lineWhere("gt", cursor.lineNo()),
                              "more than 16 numbers; expected a 4x4 matrix");
      }
      if (!text::parseReal(t, values[n])) {
        return Error::invalid(lineWhere("gt", cursor.lineNo()), showText(t) + " is not a number");
      }
      if (!std::isfinite(values[n])) {
        return Error::invalid(lineWhere("gt", cursor.lineNo()), "non-finite value " + showText(t));
      }
      lines[n++] = cursor.lineNo();
    }
  }
  if (n != kCount) {
    return Error::invalid(lineWhere("gt", std::max<std::size_t>(cursor.lineNo(), 1)),
                          "found " + std::to_string(n) + " numbers; expected 16 (a 4x4 matrix)");
  }
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T(values);
  constexpr double kRowTolerance = 1e-6;
  if (std::abs(T(3, 0)) > kRowTolerance || std::abs(T(3, 1)) > kRowTolerance ||
      std::abs(T(3, 2)) > kRowTolerance || std::abs(T(3, 3) - 1.0) > kRowTolerance) {
    return Error::invalid(lineWhere("gt", lines[12]),
                          "last row is " + formatNumber(T(3, 0)) + " " + formatNumber(T(3, 1)) +
                              " " + formatNumber(T(3, 2)) + " " + formatNumber(T(3, 3)) +
                              ", expected 0 0 0 1");
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double orthonormal_error =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(orthonormal_error < 1e-4)) {
    return Error::invalid(
        lineWhere("gt", lines[0]),
        "rotation is not orthonormal (max |R^T R - I| = " + formatNumber(orthonormal_error) + ")");
  }
  const double det = R.determinant();
  if (!(det > 0)) {
    return Error::invalid(lineWhere("gt", lines[0]),
                          "rotation is a reflection (det = " + formatNumber(det) + ")");
  }
  // The site's bound (ta/core/bounds.hpp), checked here so the error names
  // the line rather than a pose field the file does not have.
  for (int r = 0; r < 3; ++r) {
    if (std::abs(T(r, 3)) > kMaxSiteCoordM) {
      return Error::invalid(
          lineWhere("gt", lines[4 * r + 3]),
          "translation " + formatNumber(T(r, 3)) + " m is beyond the site's bound of 1e7 m");
    }
  }
  Pose pose;
  pose.translation_m = T.topRightCorner<3, 1>();
  pose.rotation = Eigen::Quaterniond(R);
  pose.rotation.normalize();
  return pose;
}

}  // namespace ta::formats
