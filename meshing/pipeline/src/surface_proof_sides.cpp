// The surface proof's one pass over the whole final mesh
// (surface_proof_sides.hpp).
#include "surface_proof_sides.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "parallel_chunks.hpp"

namespace ta::meshing::surface_index {
namespace {

// Relative slack of the side tests (an angle, in radians): a reference
// vertex this close to the plane of a final side counts as on it, and its
// triangles go to the overlay. Far above the rounding of the tests (double
// arithmetic on float positions) and far below the float positions' own
// spacing, so a vertex of a raster column (on a great circle, but for its
// rounding to float) still falls clearly on one side; and thin enough that
// the sliver it leaves between the side and the vertex, even on a triangle
// seen at 89.7 deg, is far inside the rounding margin (50 m x 1e-12 /
// cos 89.7 deg = 1e-8 m).
constexpr double kSlack = 1e-12;
// A walk along one side crosses at most this many reference edges.
constexpr std::size_t kMaxSteps = 1u << 16;

// A final triangle as the pass reads it.
struct Footprint {
  std::array<Vec3, 3> p;
  std::array<Vec3, 3> m;  // inward planes through S's origin and side i -> i + 1
  std::array<double, 3> m_norm;
  Vec3 normal;  // its plane: normal.dot(x) = offset
  double offset = 0;
  std::array<std::uint32_t, 3> ref;  // its corners' reference vertices
};

bool strictlyInside(const Footprint& f, const Vec3& x) {
  const double r = x.norm();
  for (int i = 0; i < 3; ++i) {
    if (!(f.m[i].dot(x) > kSlack * f.m_norm[i] * r)) return false;
  }
  return true;
}

class CornerPass {
 public:
  CornerPass(const Mesh& final_mesh, const Mesh& reference, const Fans& fans,
             const std::vector<std::uint32_t>& ref_of, double facing, double goal, unsigned threads)
      : final_(final_mesh),
        ref_(reference),
        fans_(fans),
        ref_of_(ref_of),
        facing_(facing),
        goal_(goal),
        threads_(threads) {}

  CornerBounds run() {
    const std::size_t count = final_.triangles.size();
    out_.proven.assign(count, 1);
    out_.bound.assign(count, 0);
    out_.worst.assign(count, Vec3::Zero());
    classifyReference();
    footprints();
    sides();
    // Each triangle's flood writes its own entries alone: the same result
    // on any thread count.
    forEachChunk(count, kFloodChunk, threads_,
                 [&](std::size_t, std::size_t begin, std::size_t end) {
                   std::unique_ptr<FloodScratch> scratch = takeScratch();
                   for (std::size_t t = begin; t < end; ++t) {
                     if (out_.proven[t]) flood(static_cast<std::uint32_t>(t), *scratch);
                   }
                   giveScratch(std::move(scratch));
                 });
    return std::move(out_);
  }

 private:
  // A flood's marks and queue. The marks span the reference: one per
  // thread, handed from chunk to chunk (one per chunk would clear that
  // much memory for every 256 triangles).
  struct FloodScratch {
    std::vector<std::uint32_t> mark, queue;
    std::uint32_t stamp = 0;
  };
  static constexpr std::size_t kFloodChunk = 256;

  std::unique_ptr<FloodScratch> takeScratch() {
    {
      const std::lock_guard<std::mutex> lock(scratch_mutex_);
      if (!idle_.empty()) {
        auto scratch = std::move(idle_.back());
        idle_.pop_back();
        return scratch;
      }
    }
    auto scratch = std::make_unique<FloodScratch>();
    scratch->mark.assign(ref_.vertices_s.size(), 0);
    return scratch;
  }
  void giveScratch(std::unique_ptr<FloodScratch> scratch) {
    const std::lock_guard<std::mutex> lock(scratch_mutex_);
    idle_.push_back(std::move(scratch));
  }

  void fail(std::uint32_t t) { out_.proven[t] = 0; }
  void raise(std::uint32_t t, double d, const Vec3& at) {
    if (d > out_.bound[t]) {
      out_.bound[t] = d;
      out_.worst[t] = at;
    }
  }

  // Folded triangles (wound against the reference), and the vertices on a
  // boundary edge or a folded triangle: where the reference may not cover.
  void classifyReference() {
    const std::size_t n = ref_.vertices_s.size();
    folded_.assign(ref_.triangles.size(), 0);
    boundary_.assign(n, 0);
    near_fold_.assign(n, 0);
    for (std::uint32_t t = 0; t < ref_.triangles.size(); ++t) {
      const Triangle& tri = ref_.triangles[t];
      const double det = at(ref_, tri[0]).dot(at(ref_, tri[1]).cross(at(ref_, tri[2])));
      if (!(det * facing_ > 0)) {
        folded_[t] = 1;
        for (const auto v : tri) near_fold_[v] = 1;
      }
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
        if (fans_.across(t, a, b) == kNone) boundary_[a] = boundary_[b] = 1;
      }
    }
  }

  void footprints() {
    const std::size_t count = final_.triangles.size();
    foot_.resize(count);
    for (std::uint32_t t = 0; t < count; ++t) {
      const Triangle& tri = final_.triangles[t];
      Footprint& f = foot_[t];
      for (int k = 0; k < 3; ++k) {
        f.p[k] = at(final_, tri[k]);
        f.ref[k] = ref_of_[tri[k]];
        if (f.ref[k] == kNone) fail(t);
      }
      const double det = f.p[0].dot(f.p[1].cross(f.p[2]));
      // Wound as the reference: its cone lies the same way round.
      if (!(det * facing_ > 0)) fail(t);
      const double sign = det < 0 ? -1 : 1;
      for (int i = 0; i < 3; ++i) {
        f.m[i] = sign * f.p[i].cross(f.p[(i + 1) % 3]);
        f.m_norm[i] = f.m[i].norm();
      }
      f.normal = (f.p[1] - f.p[0]).cross(f.p[2] - f.p[0]);
      f.offset = f.normal.dot(f.p[0]);
      if (!(std::abs(f.offset) > 0)) fail(t);
      for (int i = 0; i < 3 && out_.proven[t]; ++i) cornerCovered(t, i);
    }
  }

  // A corner on the reference's boundary: no boundary edge from it may point
  // into the triangle's angle there (the gap of its open fan would be under
  // the triangle). Its sides' walks check the sides themselves.
  void cornerCovered(std::uint32_t t, int i) {
    const Footprint& f = foot_[t];
    const std::uint32_t c = f.ref[i];
    if (near_fold_[c]) return fail(t);
    if (!boundary_[c]) return;
    const Vec3& m_out = f.m[i];
    const Vec3& m_in = f.m[(i + 2) % 3];
    for (const std::uint32_t* r = fans_.begin(c); r != fans_.end(c); ++r) {
      const Triangle& tri = ref_.triangles[*r];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
        if ((a != c && b != c) || fans_.across(*r, a, b) != kNone) continue;
        const Vec3 x = at(ref_, a == c ? b : a);
        const double reach = x.norm();
        if (m_out.dot(x) > -kSlack * f.m_norm[i] * reach &&
            m_in.dot(x) > -kSlack * f.m_norm[(i + 2) % 3] * reach)
          return fail(t);
      }
    }
  }

  // A crossing a walk met: its distance bound, at the point X on the side.
  struct Crossing {
    double d;
    Vec3 at;
  };
  // What one chunk of sides' walks met, side after side: the reference
  // triangles (walked_end: where each side's end), the crossings and
  // whether the walk reached the side's far end.
  struct WalkLog {
    std::vector<std::uint32_t> walked, walked_end;
    std::vector<Crossing> crossings;
    std::vector<std::uint32_t> crossings_end;
    std::vector<std::uint8_t> ok;
  };
  struct Side {
    std::uint32_t a, b;  // its ends' reference vertices
    std::uint32_t on[2];
    bool walk;  // a manifold side: walked
  };
  static constexpr std::size_t kSideChunk = 512;

  // Every final side once, walked through the reference from one end to the
  // other: its crossings go to the triangles on both sides of it. The walks
  // run on the threads, each into its chunk's log; the logs are applied in
  // side order after, so the result is the same on any thread count.
  void sides() {
    const std::size_t count = final_.triangles.size();
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
    keyed.reserve(3 * count);
    for (std::uint32_t t = 0; t < count; ++t) {
      const Triangle& tri = final_.triangles[t];
      for (std::uint32_t i = 0; i < 3; ++i) {
        const std::uint32_t a = tri[i], b = tri[(i + 1) % 3];
        const std::uint64_t key = (std::uint64_t{std::min(a, b)} << 32) | std::max(a, b);
        keyed.emplace_back(key, (t << 2) | i);
      }
    }
    std::sort(keyed.begin(), keyed.end());
    side_of_.assign(3 * count, kNone);
    std::vector<Side> list;
    for (std::size_t g = 0; g < keyed.size();) {
      std::size_t e = g;
      while (e < keyed.size() && keyed[e].first == keyed[g].first) ++e;
      Side side{kNone, kNone, {kNone, kNone}, e - g <= 2};
      for (std::size_t k = g; k < e; ++k) {
        const std::uint32_t t = keyed[k].second >> 2;
        side_of_[3 * t + (keyed[k].second & 3)] = static_cast<std::uint32_t>(list.size());
        if (k - g < 2) side.on[k - g] = t;
        if (!side.walk) fail(t);  // not a manifold side: the overlay
      }
      const std::uint32_t t = keyed[g].second >> 2, i = keyed[g].second & 3;
      side.a = ref_of_[final_.triangles[t][i]];
      side.b = ref_of_[final_.triangles[t][(i + 1) % 3]];
      list.push_back(side);
      g = e;
    }
    std::vector<WalkLog>& logs = logs_;
    logs.resize(chunkCount(list.size(), kSideChunk));
    forEachChunk(list.size(), kSideChunk, threads_,
                 [&](std::size_t c, std::size_t begin, std::size_t end) {
                   WalkLog& log = logs[c];
                   for (std::size_t k = begin; k < end; ++k) {
                     const Side& side = list[k];
                     log.ok.push_back(!side.walk || walk(side.a, side.b, log));
                     log.walked_end.push_back(static_cast<std::uint32_t>(log.walked.size()));
                     log.crossings_end.push_back(static_cast<std::uint32_t>(log.crossings.size()));
                   }
                 });
    walked_.resize(list.size());
    for (std::size_t c = 0; c < logs.size(); ++c) {
      const WalkLog& log = logs[c];
      std::uint32_t walked_begin = 0, crossings_begin = 0;
      for (std::size_t j = 0; j < log.ok.size(); ++j) {
        const Side& side = list[c * kSideChunk + j];
        walked_[c * kSideChunk + j] = {log.walked.data() + walked_begin,
                                       log.walked.data() + log.walked_end[j]};
        for (std::uint32_t x = crossings_begin; x < log.crossings_end[j]; ++x) {
          for (const auto t : side.on) {
            if (t == kNone) continue;
            if (log.crossings[x].d > goal_) {
              fail(t);
            } else {
              raise(t, log.crossings[x].d, log.crossings[x].at);
            }
          }
        }
        if (!log.ok[j]) {
          for (const auto t : side.on) {
            if (t != kNone) fail(t);
          }
        }
        walked_begin = log.walked_end[j];
        crossings_begin = log.crossings_end[j];
      }
    }
  }

  // A crossing on a side, into `log`: X on the side, Y on the
  // reference edge x-y (between reference triangles r and s), on one ray.
  // It is a corner of the cells over r and over s: within the bound of
  // each, or of the edge they share (seen near edge-on, X lies along the
  // ray past the edge, near their planes but far from the edge itself).
  void crossing(WalkLog& log, const Vec3& X, const Vec3& Y, const Vec3& x, const Vec3& y,
                std::uint32_t r, std::uint32_t s) const {
    double d = (X - Y).norm();
    if (d > goal_) d = segmentDistance(X, x, y);
    if (d > goal_) {
      d = 0;
      for (const std::uint32_t t : {r, s}) {
        const Triangle& tri = ref_.triangles[t];
        d = std::max(
            d, pointTriangleDistance(X, at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])));
      }
    }
    log.crossings.push_back({d, X});
  }

  // The side from reference vertex A to B, across the reference triangles
  // it passes (into log.walked, for the flood). False where the side leaves
  // the reference, meets a fold, or runs too near a reference vertex.
  bool walk(std::uint32_t A, std::uint32_t B, WalkLog& log) const {
    if (A == kNone || B == kNone) return false;
    const Vec3 a = at(ref_, A), b = at(ref_, B);
    const Vec3 n = a.cross(b);
    const double n_norm = n.norm();
    if (!(n_norm > 0)) return false;
    const auto near = [&](const Vec3& x, double s) {
      return std::abs(s) <= kSlack * n_norm * x.norm();
    };
    // The start: the triangle at A whose far edge the side crosses ahead of A.
    std::uint32_t t = kNone, x_id = kNone, y_id = kNone;
    double sx = 0, sy = 0;
    for (const std::uint32_t* r = fans_.begin(A); r != fans_.end(A); ++r) {
      const Triangle& tri = ref_.triangles[*r];
      int k = 0;
      while (tri[k] != A) ++k;
      const std::uint32_t xi = tri[(k + 1) % 3], yi = tri[(k + 2) % 3];
      if (xi == B || yi == B) {
        log.walked.push_back(*r);
        return true;  // the side is a reference edge: nothing crosses it
      }
      const Vec3 x = at(ref_, xi), y = at(ref_, yi);
      const double fx = n.dot(x), fy = n.dot(y);
      // A vertex on the side's line ahead of A: the overlay decides.
      if ((near(x, fx) && a.cross(x).dot(n) > 0) || (near(y, fy) && a.cross(y).dot(n) > 0))
        return false;
      if (t != kNone || !((fx < 0) != (fy < 0))) continue;
      const Vec3 z = x + (fx / (fx - fy)) * (y - x);
      if (!(a.cross(z).dot(n) > 0)) continue;  // behind A
      t = *r;
      x_id = xi;
      y_id = yi;
      sx = fx;
      sy = fy;
    }
    if (t == kNone) return false;  // past the reference's boundary at A
    for (std::size_t step = 0; step < kMaxSteps; ++step) {
      if (folded_[t]) return false;
      log.walked.push_back(t);
      const Vec3 x = at(ref_, x_id), y = at(ref_, y_id);
      const Vec3 n_xy = x.cross(y);
      const double along = n_xy.dot(b - a);
      if (along == 0) return false;
      const double s_side = -n_xy.dot(a) / along;
      if (!(s_side > -1e-9 && s_side < 1 + 1e-9)) return false;
      const Vec3 X = a + s_side * (b - a);
      const Vec3 Y = x + (sx / (sx - sy)) * (y - x);
      const std::uint32_t u = fans_.across(t, x_id, y_id);
      if (u == kNone) return false;  // out of the reference
      crossing(log, X, Y, x, y, t, u);
      const Triangle& next = ref_.triangles[u];
      std::uint32_t z_id = kNone;
      for (const auto v : next) {
        if (v != x_id && v != y_id) z_id = v;
      }
      if (z_id == B) {
        if (folded_[u]) return false;
        log.walked.push_back(u);
        return true;
      }
      const Vec3 z = at(ref_, z_id);
      const double sz = n.dot(z);
      if (near(z, sz)) return false;
      // u holds y -> x, x -> z, z -> y: out through the edge whose ends
      // lie either side of the side's plane.
      if ((sz < 0) == (sx < 0)) {
        x_id = z_id;
        sx = sz;
      } else {
        y_id = z_id;
        sy = sz;
      }
      t = u;
    }
    return false;
  }

  // The reference vertices inside triangle t, from those of the triangles
  // its sides' walks and its corners meet, each at its distance along its
  // ray to t.
  void flood(std::uint32_t t, FloodScratch& scratch) {
    const Footprint& f = foot_[t];
    std::vector<std::uint32_t>& mark = scratch.mark;
    std::vector<std::uint32_t>& queue = scratch.queue;
    if (++scratch.stamp == 0) {
      std::fill(mark.begin(), mark.end(), 0);
      scratch.stamp = 1;
    }
    const std::uint32_t stamp = scratch.stamp;
    for (const auto c : f.ref) mark[c] = stamp;
    queue.clear();
    const auto consider = [&](std::uint32_t v) {
      if (mark[v] == stamp) return;
      mark[v] = stamp;
      if (strictlyInside(f, at(ref_, v))) queue.push_back(v);
    };
    const auto seedFrom = [&](std::uint32_t r) {
      for (const auto v : ref_.triangles[r]) consider(v);
    };
    for (const auto c : f.ref) {
      for (const std::uint32_t* r = fans_.begin(c); r != fans_.end(c); ++r) seedFrom(*r);
    }
    for (int i = 0; i < 3; ++i) {
      const std::uint32_t s = side_of_[3 * t + i];
      for (const std::uint32_t* r = walked_[s].first; r != walked_[s].second; ++r) seedFrom(*r);
    }
    for (std::size_t head = 0; head < queue.size(); ++head) {
      const std::uint32_t v = queue[head];
      if (boundary_[v] || near_fold_[v]) return fail(t);
      const Vec3 p = at(ref_, v);
      const double towards = f.normal.dot(p);
      if (!(towards * f.offset > 0)) return fail(t);
      const Vec3 X = p * (f.offset / towards);
      double d = (X - p).norm();
      // Seen near edge-on, X slides along p's ray: then each cell at p
      // against its own triangle, which is what the cell's bound needs.
      if (d > goal_) {
        d = 0;
        for (const std::uint32_t* r = fans_.begin(v); r != fans_.end(v) && d <= goal_; ++r) {
          const Triangle& tri = ref_.triangles[*r];
          d = std::max(
              d, pointTriangleDistance(X, at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])));
        }
        if (d > goal_) return fail(t);
      }
      raise(t, d, X);
      for (const std::uint32_t* r = fans_.begin(v); r != fans_.end(v); ++r) seedFrom(*r);
    }
  }

  const Mesh& final_;
  const Mesh& ref_;
  const Fans& fans_;
  const std::vector<std::uint32_t>& ref_of_;
  const double facing_, goal_;
  const unsigned threads_;
  CornerBounds out_;
  std::vector<Footprint> foot_;
  std::vector<std::uint8_t> folded_, boundary_, near_fold_;
  std::vector<std::uint32_t> side_of_;  // per final triangle side (3t + i): its side's index
  std::vector<WalkLog> logs_;           // the walks' logs, per chunk of sides
  // per side, the reference triangles its walk met (in logs_)
  std::vector<std::pair<const std::uint32_t*, const std::uint32_t*>> walked_;
  std::mutex scratch_mutex_;
  std::vector<std::unique_ptr<FloodScratch>> idle_;
};

}  // namespace

CornerBounds proveByCorners(const Mesh& final_mesh, const Mesh& reference, const Fans& fans,
                            const std::vector<std::uint32_t>& ref_of, double facing, double goal,
                            unsigned threads) {
  return CornerPass(final_mesh, reference, fans, ref_of, facing, goal, threads).run();
}

}  // namespace ta::meshing::surface_index
