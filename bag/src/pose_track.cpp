#include "ta/bag/pose_track.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>

namespace ta::bag {

std::string stampText(Stamp t) {
  const std::int64_t sec = t.ns >= 0 ? t.ns / 1000000000 : -((-t.ns + 999999999) / 1000000000);
  const std::int64_t frac = t.ns - sec * 1000000000;
  char buf[48];
  std::snprintf(buf, sizeof buf, "%" PRId64 ".%09" PRId64, sec, frac);
  return buf;
}

namespace {

std::string seconds(std::int64_t ns) {
  // Nanoseconds as seconds, at least to the millisecond, to the nanosecond if need be.
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9f", static_cast<double>(ns) * 1e-9);
  std::string text = buf;
  const auto dot = text.find('.');
  while (text.size() > dot + 4 && text.back() == '0') text.pop_back();
  return text + " s";
}

}  // namespace

Pose compose(const Pose& a, const Pose& b) {
  Pose out;
  out.translation_m = a.rotation * b.translation_m + a.translation_m;
  out.rotation = (a.rotation * b.rotation).normalized();
  if (a.covariance || b.covariance) {
    Eigen::Matrix<double, 6, 6> J = Eigen::Matrix<double, 6, 6>::Zero();
    const Eigen::Matrix3d R = a.rotation.toRotationMatrix();
    J.block<3, 3>(0, 0) = R;
    J.block<3, 3>(3, 3) = R;
    Eigen::Matrix<double, 6, 6> c = Eigen::Matrix<double, 6, 6>::Zero();
    if (b.covariance) c = J * *b.covariance * J.transpose();
    if (a.covariance) c += *a.covariance;
    out.covariance = 0.5 * (c + c.transpose());
  }
  return out;
}

void PoseTrack::add(Stamp t, const Pose& T_parent_child) {
  if (!samples_.empty() && t < samples_.back().first) sorted_ = false;
  samples_.emplace_back(t, T_parent_child);
}

void PoseTrack::sort() const {
  if (sorted_) return;
  std::stable_sort(samples_.begin(), samples_.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  sorted_ = true;
}

Result<Pose> PoseTrack::at(Stamp t, double max_gap_s) const {
  sort();
  const std::string where = "stamp " + stampText(t);
  if (samples_.empty()) return Error::invalid(where, "no pose at all");
  const auto after = std::lower_bound(samples_.begin(), samples_.end(), t,
                                      [](const auto& s, Stamp v) { return s.first < v; });
  if (after != samples_.end() && after->first == t) return after->second;
  if (after == samples_.begin()) {
    return Error::invalid(where, "no pose before it (the first is " +
                                     seconds(after->first.ns - t.ns) +
                                     " later; poses are never extrapolated)");
  }
  const auto before = std::prev(after);
  if (after == samples_.end()) {
    return Error::invalid(where, "no pose after it (the last is " +
                                     seconds(t.ns - before->first.ns) +
                                     " earlier; poses are never extrapolated)");
  }
  const auto max_gap_ns = static_cast<std::int64_t>(std::llround(max_gap_s * 1e9));
  const std::int64_t gap_before = t.ns - before->first.ns, gap_after = after->first.ns - t.ns;
  if (gap_before > max_gap_ns || gap_after > max_gap_ns) {
    return Error::invalid(where, "the poses around it are " + seconds(gap_before) + " before and " +
                                     seconds(gap_after) + " after, more than " +
                                     seconds(max_gap_ns) + " away: not interpolated");
  }
  const double s = static_cast<double>(gap_before) / static_cast<double>(gap_before + gap_after);
  const Pose& a = before->second;
  const Pose& b = after->second;
  Pose out;
  out.translation_m = a.translation_m + s * (b.translation_m - a.translation_m);
  out.rotation = a.rotation.slerp(s, b.rotation).normalized();
  out.covariance = s <= 0.5 ? a.covariance : b.covariance;
  return out;
}

void TfTree::add(const StampedTransform& t, bool is_static) {
  Link& link = links_[t.child_frame_id];
  if (link.parent.empty()) link.parent = t.frame_id;
  if (is_static) {
    link.fixed = t.T_parent_child;
  } else {
    link.track.add(t.stamp, t.T_parent_child);
  }
}

Result<Pose> TfTree::lookup(const std::string& root, const std::string& frame, Stamp t,
                            double max_gap_s) const {
  Pose T = Pose::identity();
  std::string cur = frame;
  // A chain longer than this is a loop.
  for (int depth = 0; depth < 256 && cur != root; ++depth) {
    const auto it = links_.find(cur);
    if (it == links_.end()) {
      return Error::invalid("tf", "no transform to '" + cur +
                                      "' in /tf or /tf_static (on the way from '" + root +
                                      "' to '" + frame + "')");
    }
    const Link& link = it->second;
    Pose step;
    if (link.fixed) {
      step = *link.fixed;
    } else {
      Result<Pose> at = link.track.at(t, max_gap_s);
      if (!at.ok()) {
        Error e = std::move(at).takeError();
        e.where = "tf " + link.parent + " -> " + cur + ": " + e.where;
        return e;
      }
      step = *at;
    }
    T = depth == 0 ? step : compose(step, T);
    cur = link.parent;
  }
  if (cur != root)
    return Error::invalid("tf", "the chain from '" + frame + "' does not reach '" + root + "'");
  return T;
}

}  // namespace ta::bag
