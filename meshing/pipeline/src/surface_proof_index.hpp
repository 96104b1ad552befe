#pragma once
// Private to the surface proof (surface_proof.cpp): the exact distances (by
// point_triangle.hpp), and the reference's indexes: its fans (the walk's
// connectivity), a tree of triangle boxes (the tight pass's candidates) and
// the map from a final mesh's vertices to the reference's.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <mutex>
#include <optional>
#include <vector>

#include "parallel_chunks.hpp"
#include "point_triangle.hpp"
#include "ta/core/mesh.hpp"

namespace ta::meshing::surface_index {

using Vec3 = Eigen::Vector3d;
inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

inline double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  return std::sqrt(detail::pointSegmentDistanceSq(p, a, b));
}

// Exact distance from p to the triangle abc (point_triangle.hpp).
inline double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  return std::sqrt(detail::pointTriangleDistanceSq(p, a, b, c));
}

inline Vec3 at(const Mesh& mesh, std::uint32_t v) {
  return mesh.vertices_s[v].cast<double>();
}

// The reference's triangles around each vertex (offsets and ids), which is
// all the connectivity the overlay needs: the triangle across an edge is
// found in the fan of one of its ends. Built on up to `threads` threads,
// the same on any count.
class Fans {
 public:
  explicit Fans(const Mesh& mesh, unsigned threads = 1) : mesh_(mesh) {
    const std::size_t n = mesh.vertices_s.size();
    offsets_.assign(n + 1, 0);
    for (const auto& t : mesh.triangles) {
      for (const auto v : t) ++offsets_[v + 1];
    }
    for (std::size_t v = 0; v < n; ++v) offsets_[v + 1] += offsets_[v];
    ids_.resize(offsets_[n]);
    std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
      for (const auto v : mesh.triangles[t]) ids_[fill[v]++] = t;
    }
    linkEdges(threads);
  }

  const std::uint32_t* begin(std::uint32_t v) const { return ids_.data() + offsets_[v]; }
  const std::uint32_t* end(std::uint32_t v) const { return ids_.data() + offsets_[v + 1]; }
  bool empty(std::uint32_t v) const { return offsets_[v] == offsets_[v + 1]; }

  // The triangle across t's directed edge a -> b: the one triangle other
  // than t that holds a and b, when it holds the edge as b -> a (the same
  // winding); kNone at a boundary, a non-manifold edge or a winding flip.
  std::uint32_t across(std::uint32_t t, std::uint32_t a, std::uint32_t b) const {
    const Triangle& tri = mesh_.triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] == a && tri[(k + 1) % 3] == b) return across_[3 * t + k];
    }
    return search(t, a, b);  // not an edge of t as wound: rare, searched
  }

  std::size_t bytes() const { return 4 * (offsets_.size() + ids_.size() + across_.size()); }

 private:
  std::uint32_t search(std::uint32_t t, std::uint32_t a, std::uint32_t b) const {
    std::uint32_t found = kNone;
    int sharing = 0;
    for (const std::uint32_t* u = begin(a); u != end(a); ++u) {
      if (*u == t) continue;
      const Triangle& tri = mesh_.triangles[*u];
      for (int k = 0; k < 3; ++k) {
        if (tri[k] != b) continue;
        ++sharing;
        if (tri[(k + 1) % 3] == a) found = *u;
      }
    }
    return sharing == 1 ? found : kNone;
  }

  // across_ for every directed edge at once, one fan at a time: around a,
  // each neighbour's count of triangles holding it and the last that holds
  // it -> a; a -> b has a triangle across when exactly two hold b, the
  // other one as b -> a. A fan writes only the entries of its own corners:
  // one range of fans a thread, each with its own counts.
  void linkEdges(unsigned threads) {
    const std::size_t n = offsets_.size() - 1;
    across_.assign(3 * mesh_.triangles.size(), kNone);
    const std::size_t per_thread = std::max<std::size_t>(1, chunkCount(n, std::max(threads, 1u)));
    forEachChunk(n, per_thread, threads, [&](std::size_t, std::size_t first, std::size_t last) {
      linkFans(static_cast<std::uint32_t>(first), static_cast<std::uint32_t>(last));
    });
  }

  void linkFans(std::uint32_t first, std::uint32_t last) {
    const std::size_t n = offsets_.size() - 1;
    std::vector<std::uint32_t> seen_by(n, kNone), count(n, 0), into(n, kNone);
    for (std::uint32_t a = first; a < last; ++a) {
      for (const std::uint32_t* u = begin(a); u != end(a); ++u) {
        const Triangle& tri = mesh_.triangles[*u];
        const int k = tri[0] == a ? 0 : tri[1] == a ? 1 : 2;
        const std::uint32_t next = tri[(k + 1) % 3], prev = tri[(k + 2) % 3];
        for (const std::uint32_t w : {next, prev}) {
          if (seen_by[w] != a) {
            seen_by[w] = a;
            count[w] = 0;
            into[w] = kNone;
          }
          ++count[w];
        }
        into[prev] = *u;
      }
      for (const std::uint32_t* u = begin(a); u != end(a); ++u) {
        const Triangle& tri = mesh_.triangles[*u];
        const int k = tri[0] == a ? 0 : tri[1] == a ? 1 : 2;
        const std::uint32_t b = tri[(k + 1) % 3];
        if (count[b] == 2 && into[b] != *u) across_[3 * *u + k] = into[b];
      }
    }
  }

  const Mesh& mesh_;
  std::vector<std::uint32_t> offsets_, ids_;
  std::vector<std::uint32_t> across_;  // per triangle t and slot k: across tri[k] -> tri[k + 1]
};

// The reference's triangles by their boxes, for the few proofs that need
// every triangle near a place: the part nearest a point may be one no walk
// across vertices reaches (across a shadow hole). Triangles in Morton order
// of their centroids, leaves of kLeaf, and a complete binary tree of float
// boxes over the leaves (exact: the vertices are floats); about 16 bytes a
// triangle, built once a proof first needs it.
class TriangleBoxes {
 public:
  explicit TriangleBoxes(const Mesh& mesh) {
    const std::size_t n = mesh.triangles.size();
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max());
    Eigen::Vector3f hi = -lo;
    for (const auto& p : mesh.vertices_s) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    const Eigen::Vector3f scale =
        (1023.0f / (hi - lo).cwiseMax(Eigen::Vector3f::Constant(1e-6f)).array()).matrix();
    const auto spread = [](std::uint32_t x) {  // 10 bits to every third of 30
      x = (x | (x << 16)) & 0x030000FFu;
      x = (x | (x << 8)) & 0x0300F00Fu;
      x = (x | (x << 4)) & 0x030C30C3u;
      return (x | (x << 2)) & 0x09249249u;
    };
    std::vector<std::uint32_t> code(n);
    for (std::uint32_t t = 0; t < n; ++t) {
      const auto& tri = mesh.triangles[t];
      const Eigen::Vector3f c =
          (mesh.vertices_s[tri[0]] + mesh.vertices_s[tri[1]] + mesh.vertices_s[tri[2]]) / 3.0f;
      const Eigen::Vector3f q = ((c - lo).array() * scale.array()).matrix();
      std::uint32_t key = 0;
      for (int k = 0; k < 3; ++k) {
        key |= spread(static_cast<std::uint32_t>(std::clamp(q[k], 0.0f, 1023.0f))) << k;
      }
      code[t] = key;
    }
    // By code, ties in triangle order: three stable 10-bit counting passes
    // over the 30-bit codes, cheaper than sorting 64-bit (code, id) keys.
    order_.resize(n);
    for (std::uint32_t t = 0; t < n; ++t) order_[t] = t;
    std::vector<std::uint32_t> into(n);
    for (int shift = 0; shift < 30; shift += 10) {
      std::array<std::uint32_t, 1025> start{};
      for (const auto t : order_) ++start[((code[t] >> shift) & 1023u) + 1];
      for (std::size_t b = 1; b < start.size(); ++b) start[b] += start[b - 1];
      for (const auto t : order_) into[start[(code[t] >> shift) & 1023u]++] = t;
      order_.swap(into);
    }
    const std::size_t leaves = (n + kLeaf - 1) / kLeaf;
    first_leaf_ = 1;
    while (first_leaf_ < leaves) first_leaf_ *= 2;
    --first_leaf_;  // heap layout: node i has children 2i+1 and 2i+2
    const Box empty{Eigen::Vector3f::Constant(std::numeric_limits<float>::max()),
                    Eigen::Vector3f::Constant(-std::numeric_limits<float>::max())};
    nodes_.assign(2 * first_leaf_ + 1, empty);
    for (std::size_t leaf = 0; leaf < leaves; ++leaf) {
      Box& b = nodes_[first_leaf_ + leaf];
      for (std::size_t i = leaf * kLeaf; i < std::min(n, (leaf + 1) * kLeaf); ++i) {
        for (const auto v : mesh.triangles[order_[i]]) {
          b.lo = b.lo.cwiseMin(mesh.vertices_s[v]);
          b.hi = b.hi.cwiseMax(mesh.vertices_s[v]);
        }
      }
    }
    for (std::size_t i = first_leaf_; i-- > 0;) {
      const Box &l = nodes_[2 * i + 1], &r = nodes_[2 * i + 2];
      nodes_[i] = {l.lo.cwiseMin(r.lo), l.hi.cwiseMax(r.hi)};
    }
  }

  // The smallest of `best` and f(t) over the triangles whose box comes
  // within the smallest so far of p (f(t): a distance from p to triangle t,
  // at least the distance to its box): a nearest search that prunes as it
  // finds.
  template <class F>
  double nearest(const Vec3& p, double best, F&& f) const {
    descend(
        [&](const Box& b) {
          const Vec3 gap =
              (b.lo.cast<double>() - p).cwiseMax(p - b.hi.cast<double>()).cwiseMax(Vec3::Zero());
          return gap.squaredNorm() <= best * best;
        },
        [&](std::uint32_t t) { best = std::min(best, f(t, best)); });
    return best;
  }

  // Calls f(t) for every triangle whose box meets [lo, hi].
  template <class F>
  void overlapping(const Vec3& lo, const Vec3& hi, F&& f) const {
    descend(
        [&](const Box& b) {
          return !((b.lo.cast<double>().array() > hi.array()).any() ||
                   (b.hi.cast<double>().array() < lo.array()).any());
        },
        f);
  }

 private:
  static constexpr std::size_t kLeaf = 8;
  struct Box {
    Eigen::Vector3f lo, hi;  // empty when lo > hi
  };

  // Depth first through the nodes `enter` accepts, `visit` on each triangle
  // of the leaves reached (enter is asked again at every node, so it may
  // narrow as visit learns).
  template <class Enter, class Visit>
  void descend(Enter&& enter, Visit&& visit) const {
    std::uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const std::size_t i = stack[--top];
      if (!enter(nodes_[i])) continue;
      if (i < first_leaf_) {
        stack[top++] = static_cast<std::uint32_t>(2 * i + 2);
        stack[top++] = static_cast<std::uint32_t>(2 * i + 1);
        continue;
      }
      const std::size_t leaf = i - first_leaf_;
      for (std::size_t k = leaf * kLeaf; k < std::min(order_.size(), (leaf + 1) * kLeaf); ++k) {
        visit(order_[k]);
      }
    }
  }

  std::vector<std::uint32_t> order_;
  std::vector<Box> nodes_;
  std::size_t first_leaf_ = 0;
};

// TriangleBoxes built on first use, once, from any thread.
class LazyBoxes {
 public:
  explicit LazyBoxes(const Mesh& mesh) : mesh_(mesh) {}
  const TriangleBoxes& get() const {
    std::call_once(once_, [this] { boxes_.emplace(mesh_); });
    return *boxes_;
  }

 private:
  const Mesh& mesh_;
  mutable std::once_flag once_;
  mutable std::optional<TriangleBoxes> boxes_;
};

// For each final vertex, the reference vertex at the same position that
// some reference triangle uses (kNone: none): decimation keeps input
// positions, so a decimated mesh's corners are reference vertices.
inline std::vector<std::uint32_t> referenceVertices(const Mesh& final_mesh, const Mesh& reference,
                                                    const Fans& fans) {
  const auto key = [](const Eigen::Vector3f& p) {
    std::uint32_t b[3];
    std::memcpy(b, p.data(), sizeof b);
    std::uint64_t h = (std::uint64_t{b[0]} * 0x9E3779B97F4A7C15ull) ^
                      (std::uint64_t{b[1]} * 0xC2B2AE3D27D4EB4Full) ^
                      (std::uint64_t{b[2]} * 0x165667B19E3779F9ull);
    return h ^ (h >> 29);
  };
  const std::size_t n = final_mesh.vertices_s.size();
  std::size_t size = 16;
  while (size < 2 * n) size *= 2;
  std::vector<std::uint32_t> slot(size, kNone);  // final vertex ids, open addressing
  for (std::uint32_t v = 0; v < n; ++v) {
    std::size_t i = key(final_mesh.vertices_s[v]) & (size - 1);
    while (slot[i] != kNone) i = (i + 1) & (size - 1);
    slot[i] = v;
  }
  std::vector<std::uint32_t> out(n, kNone);
  for (std::uint32_t r = 0; r < reference.vertices_s.size(); ++r) {
    if (fans.empty(r)) continue;
    const Eigen::Vector3f& p = reference.vertices_s[r];
    for (std::size_t i = key(p) & (size - 1); slot[i] != kNone; i = (i + 1) & (size - 1)) {
      const std::uint32_t v = slot[i];
      if (out[v] == kNone && final_mesh.vertices_s[v] == p) out[v] = r;
    }
  }
  return out;
}

}  // namespace ta::meshing::surface_index
