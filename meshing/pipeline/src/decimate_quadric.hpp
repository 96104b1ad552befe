#pragma once
// Private to the decimation: the quadric error metrics (Garland and Heckbert
// 1997) that order its collapses, and the table that carries them between
// passes.

#include <Eigen/Core>
#include <cassert>
#include <cstdint>
#include <vector>

#include "large_vector.hpp"

namespace ta::meshing::detail {

using V3 = Eigen::Vector3d;

// A symmetric 4x4 quadric, upper triangle. The off-diagonal terms are kept
// doubled (q[1], q[2], q[3], q[5], q[6], q[8]): eval needs them so, and
// doubling is exact in binary floating point (2a + 2b rounds to exactly
// 2(a + b)), so eval gives the same bits as doubling each term there would,
// with six multiplications fewer. eval runs a few dozen times a collapse.
struct Quadric {
  double q[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};

  void addPlane(const V3& n, double d, double w) {
    q[0] += w * n.x() * n.x();
    q[1] += 2 * (w * n.x() * n.y());
    q[2] += 2 * (w * n.x() * n.z());
    q[3] += 2 * (w * n.x() * d);
    q[4] += w * n.y() * n.y();
    q[5] += 2 * (w * n.y() * n.z());
    q[6] += 2 * (w * n.y() * d);
    q[7] += w * n.z() * n.z();
    q[8] += 2 * (w * n.z() * d);
    q[9] += w * d * d;
  }
  Quadric& operator+=(const Quadric& o) {
    for (int i = 0; i < 10; ++i) q[i] += o.q[i];
    return *this;
  }
  // p^T Q p, term by term in a fixed order (the order of the sums is part of
  // the output: costs decide the order of collapses).
  double eval(const V3& p) const {
    const double x = p.x(), y = p.y(), z = p.z();
    return q[0] * x * x + q[1] * x * y + q[2] * x * z + q[3] * x + q[4] * y * y + q[5] * y * z +
           q[6] * y + q[7] * z * z + q[8] * z + q[9];
  }
};

// The quadrics of the vertices still live after a first strip pass, by
// vertex, for the passes after it: a compact array in vertex order and a
// bitmap with a rank per 64 vertices. Later passes only remove vertices, so
// every vertex they ask for is in it; at 500k points it holds ~90k quadrics
// where an array by vertex would hold (and zero, and write) all of them.
class QuadricTable {
 public:
  bool empty() const { return words_.empty(); }
  // `live[v]`: whether v has a quadric; `quadrics`: theirs, in vertex order.
  void assign(const std::vector<std::uint8_t>& live, LargeVector<Quadric> quadrics);
  // v's quadric; v must be one of assign's live vertices.
  Quadric& operator[](std::uint32_t v) {
    const std::uint64_t word = words_[v / 64], below = (std::uint64_t{1} << (v % 64)) - 1;
    assert((word >> (v % 64)) & 1);
    return quadrics_[ranks_[v / 64] +
                     static_cast<std::uint32_t>(__builtin_popcountll(word & below))];
  }

 private:
  std::vector<std::uint64_t> words_;
  std::vector<std::uint32_t> ranks_;
  LargeVector<Quadric> quadrics_;
};

}  // namespace ta::meshing::detail
