#pragma once
// Poses at a cloud's stamp: one transform's samples over time, interpolated
// between the two that bracket the stamp (translation linearly, rotation by
// SLERP), refused rather than extrapolated; and tf2's tree of such tracks
// (/tf, /tf_static) composed along the chain between two frames.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "ta/bag/messages.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"

namespace ta::bag {

// The default and largest gap to a bracketing pose (DESIGN: never extrapolate).
inline constexpr double kMaxPoseGapS = 0.5;

// A stamp as seconds with nanoseconds, "1700000000.250000000", for messages.
std::string stampText(Stamp t);

class PoseTrack {
 public:
  void add(Stamp t, const Pose& T_parent_child);
  bool empty() const { return samples_.empty(); }
  std::size_t size() const { return samples_.size(); }

  // The transform at `t`: a sample's own pose when one is at `t` exactly
  // (bit for bit), else the interpolation between the last sample before `t`
  // and the first after, each within `max_gap_s` of `t`; the covariance of
  // the nearer. Errors (kInvalid, where "stamp <t>"): no sample before or
  // none after `t` (no extrapolation), or one of the two farther than
  // max_gap_s, naming the gap in seconds.
  Result<Pose> at(Stamp t, double max_gap_s = kMaxPoseGapS) const;

 private:
  void sort() const;
  mutable std::vector<std::pair<Stamp, Pose>> samples_;
  mutable bool sorted_ = true;
};

// tf2's frames: each child frame has one parent, a static transform
// (/tf_static) or a track of dynamic ones (/tf).
class TfTree {
 public:
  void add(const StampedTransform& t, bool is_static);

  // T_root_frame at `t`: the chain from `frame` up to `root`, each dynamic
  // link at `t` (PoseTrack::at). Errors name the frame where the chain
  // breaks ("no transform to 'base_link' in /tf or /tf_static"), or the link
  // and stamp whose poses are too far.
  Result<Pose> lookup(const std::string& root, const std::string& frame, Stamp t,
                      double max_gap_s = kMaxPoseGapS) const;

 private:
  struct Link {
    std::string parent;
    std::optional<Pose> fixed;
    PoseTrack track;
  };
  std::map<std::string, Link> links_;
};

// a * b with covariance (if any) of b rotated into a's frame and a's added.
Pose compose(const Pose& a, const Pose& b);

}  // namespace ta::bag
