// Internal to the pipeline (meshing/pipeline/src): a plain 3-vector of doubles for the per-triangle
// loops of the shadow filter and the statistics.
//
// Each operation is written in the order Eigen 3.4 evaluates the same
// expression on Eigen::Vector3d, so the results are the same bits (no FMA:
// the build targets baseline x86-64): cross as Eigen's cross, sums of three
// as (x + y) + z (Eigen reduces a pair as one packet, then adds the third),
// a float vertex widened exactly. A row of a column-major Matrix3d is not
// contiguous, and Eigen sums it x + (y + z); callers that stand in for
// R.row(i).dot(v) write that order themselves. The bits were checked equal
// on 20M random cases when this replaced Eigen; statistics_test checks
// agreement within rounding, which any compiler flags keep. Spelled out,
// the compiler keeps the values in scalar registers; Eigen's
// half-vectorized size-3 code spends about as many instructions again on
// shuffles.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace ta::meshing {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

inline Vec3 toVec3(const Eigen::Vector3f& p) {
  return {static_cast<double>(p.x()), static_cast<double>(p.y()), static_cast<double>(p.z())};
}
inline Vec3 toVec3(const Eigen::Vector3d& p) {
  return {p.x(), p.y(), p.z()};
}
inline Vec3 operator+(const Vec3& a, const Vec3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Vec3 operator-(const Vec3& a, const Vec3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Vec3 operator/(const Vec3& a, double s) {
  return {a.x / s, a.y / s, a.z / s};
}
inline double dot(const Vec3& a, const Vec3& b) {
  return (a.x * b.x + a.y * b.y) + a.z * b.z;
}
inline double squaredNorm(const Vec3& a) {
  return (a.x * a.x + a.y * a.y) + a.z * a.z;
}
inline double norm(const Vec3& a) {
  return std::sqrt(squaredNorm(a));
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace ta::meshing
