#include "draco_codec.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "ta/meshing/decimate.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace {

using ta::ErrorCode;
using ta::Mesh;
using ta::storage::decodeDraco;
using ta::storage::encodeDraco;
using ta::storage::positionBitsFor;
using ta::storage::quantizationErrorBound;

// A gently curved heightfield of n x n vertices, `spacing_m` apart, wound
// counter-clockwise seen from above.
Mesh gridMesh(int n, double spacing_m) {
  Mesh m;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = 2.0 + i * spacing_m, y = -1.0 + j * spacing_m;
      m.vertices_s.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                static_cast<float>(-0.5 + 0.05 * std::sin(x) * std::cos(y)));
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * n + i), b = a + 1,
                 c = a + static_cast<std::uint32_t>(n), d = c + 1;
      m.triangles.push_back({a, b, d});
      m.triangles.push_back({a, d, c});
    }
  }
  return m;
}

const ta::sim::Site& site() {
  static const ta::sim::Site s = [] {
    auto built = ta::sim::Site::build({});
    REQUIRE(built.ok());
    return std::move(built).value();
  }();
  return s;
}

// A simulator scan of the rock field, meshed and decimated at the defaults
// (target 0.9, 1.5 cm) with `reserved_error_m` kept back for quantization.
ta::meshing::MeshedScan meshedSimulatorScan(double reserved_error_m) {
  ta::sim::LidarParams lidar;
  lidar.target_points = 20000;
  ta::sim::ScanRequest request;
  request.rover = {42.0, 15.0, 0.0};
  auto sim = ta::sim::simulateScan(site(), request, lidar);
  REQUIRE(sim.ok());
  ta::meshing::MeshingParams params;
  params.decimation.reserved_error_m = reserved_error_m;
  auto meshed = ta::meshing::meshScan(sim->scan, params);
  REQUIRE(meshed.ok());
  return std::move(meshed).value();
}

// For each vertex of `from`, the index of the nearest vertex of `to`, and the
// largest of those distances (brute force: the meshes here are small).
struct Nearest {
  std::vector<std::uint32_t> index;
  double max_distance_m = 0;
};
Nearest nearestVertices(const Mesh& from, const Mesh& to) {
  Nearest out;
  for (const auto& p : from.vertices_s) {
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t best_i = 0;
    for (std::uint32_t i = 0; i < to.vertices_s.size(); ++i) {
      const double d = (p.cast<double>() - to.vertices_s[i].cast<double>()).squaredNorm();
      if (d < best) {
        best = d;
        best_i = i;
      }
    }
    out.index.push_back(best_i);
    out.max_distance_m = std::max(out.max_distance_m, std::sqrt(best));
  }
  return out;
}

// A triangle as its indices rotated to start at the smallest: same winding,
// same key.
ta::Triangle canonical(ta::Triangle t) {
  std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
  return t;
}

// What every decode of arbitrary bytes must give: kCorrupt naming `where`, or
// a mesh a caller can use without checking it.
void requireCorruptOrValid(const std::string& bytes, const std::string& where) {
  auto decoded = decodeDraco(bytes, where);
  if (!decoded.ok()) {
    REQUIRE(decoded.error().code == ErrorCode::kCorrupt);
    REQUIRE(decoded.error().where == where);
    return;
  }
  const Mesh& m = *decoded;
  REQUIRE(m.vertexCount() > 0);
  REQUIRE(m.triangleCount() > 0);
  for (const auto& t : m.triangles) {
    for (const auto v : t) REQUIRE(v < m.vertexCount());
  }
  for (const auto& v : m.vertices_s) REQUIRE(v.allFinite());
}

}  // namespace

TEST_CASE("a small mesh round-trips through Draco with its triangles, winding and bound") {
  const Mesh mesh = gridMesh(12, 0.25);
  auto enc = encodeDraco(mesh, 0.001);
  REQUIRE(enc.ok());
  CHECK(enc->quantization_error_m <= 0.001);
  CHECK(enc->quantization_error_m > 0);
  CHECK(enc->position_bits >= 1);
  CHECK(enc->position_bits <= 22);
  auto dec = decodeDraco(enc->bytes, "submap 1");
  REQUIRE(dec.ok());
  REQUIRE(dec->vertexCount() == mesh.vertexCount());
  REQUIRE(dec->triangleCount() == mesh.triangleCount());

  // Every decoded vertex sits within the bound of an original one, and the
  // other way round; the spacing (25 cm) makes the match one-to-one.
  const Nearest to_original = nearestVertices(*dec, mesh);
  CHECK(to_original.max_distance_m <= enc->quantization_error_m);
  CHECK(std::set<std::uint32_t>(to_original.index.begin(), to_original.index.end()).size() ==
        mesh.vertexCount());
  CHECK(ta::meshing::measureMaxError(mesh.vertices_s, *dec) <= enc->quantization_error_m);

  // The same triangles, wound the same way, whatever order Draco chose.
  std::set<ta::Triangle> original, decoded;
  for (const auto& t : mesh.triangles) original.insert(canonical(t));
  for (const auto& t : dec->triangles) {
    decoded.insert(
        canonical({to_original.index[t[0]], to_original.index[t[1]], to_original.index[t[2]]}));
  }
  CHECK(decoded == original);
}

TEST_CASE("a meshed simulator scan round-trips through Draco within quantization_error_m") {
  const ta::meshing::MeshedScan meshed = meshedSimulatorScan(0.0);
  const Mesh& mesh = meshed.mesh;
  REQUIRE(mesh.triangleCount() > 1000);
  for (const double budget_m : {0.0005, 0.001, 0.003}) {
    INFO("budget " << budget_m << " m");
    auto enc = encodeDraco(mesh, budget_m);
    REQUIRE(enc.ok());
    CHECK(enc->quantization_error_m <= budget_m);
    auto dec = decodeDraco(enc->bytes, "submap 2");
    REQUIRE(dec.ok());
    CHECK(dec->triangleCount() == mesh.triangleCount());
    CHECK(dec->vertexCount() >= mesh.vertexCount());
    CHECK(nearestVertices(*dec, mesh).max_distance_m <= enc->quantization_error_m);
    CHECK(nearestVertices(mesh, *dec).max_distance_m <= enc->quantization_error_m);
    CHECK(ta::meshing::measureMaxError(mesh.vertices_s, *dec) <= enc->quantization_error_m);
  }
}

// An intensity as a LIDAR reports it (a whole number), from the point alone.
float intensityOf(const Eigen::Vector3f& p_s) {
  return std::round(100.0f * p_s.norm()) + static_cast<float>(static_cast<int>(1e4f * p_s.z()) % 7);
}

TEST_CASE(
    "a scan's intensity rides to both meshes' vertices and through Draco exactly, the geometry "
    "and its bytes as they were without it") {
  ta::sim::LidarParams lidar;
  lidar.target_points = 8000;
  ta::sim::ScanRequest request;
  request.rover = {42.0, 15.0, 0.0};
  auto sim = ta::sim::simulateScan(site(), request, lidar);
  REQUIRE(sim.ok());
  ta::Scan scan = sim->scan;
  REQUIRE_FALSE(scan.cloud.hasIntensity());
  const ta::meshing::MeshingParams params;
  const auto plain = ta::meshing::meshScan(scan, params);
  REQUIRE(plain.ok());
  for (const auto& p : scan.cloud.points_s) scan.cloud.intensity.push_back(intensityOf(p));
  const auto with = ta::meshing::meshScan(scan, params);
  REQUIRE(with.ok());
  for (const auto* m : {&with->full_resolution, &with->mesh}) {
    REQUIRE(m->intensity.size() == m->vertices_s.size());
    std::size_t wrong = 0;
    for (std::size_t v = 0; v < m->vertices_s.size(); ++v)
      wrong += m->intensity[v] != intensityOf(m->vertices_s[v]);
    CHECK(wrong == 0);
  }
  CHECK(with->mesh.vertices_s == plain->mesh.vertices_s);
  CHECK(with->mesh.triangles == plain->mesh.triangles);
  CHECK(with->full_resolution.vertices_s == plain->full_resolution.vertices_s);
  CHECK(plain->mesh.intensity.empty());

  const auto bare = encodeDraco(plain->mesh, 0.001);
  const auto rich = encodeDraco(with->mesh, 0.001);
  REQUIRE(bare.ok());
  REQUIRE(rich.ok());
  Mesh stripped = with->mesh;
  stripped.intensity.clear();
  CHECK(encodeDraco(stripped, 0.001)->bytes == bare->bytes);
  CHECK(rich->bytes.size() > bare->bytes.size());
  const auto bare_back = decodeDraco(bare->bytes, "bare");
  const auto rich_back = decodeDraco(rich->bytes, "rich");
  REQUIRE(bare_back.ok());
  REQUIRE(rich_back.ok());
  // The same decoded surface, bit for bit, numbered in another order (the
  // decoder walks the attributes' connectivity too).
  CHECK(rich_back->triangleCount() == bare_back->triangleCount());
  CHECK(rich_back->vertexCount() == bare_back->vertexCount());
  const auto corners = [](const Mesh& m) {
    std::multiset<std::array<float, 9>> out;
    for (const auto& t : m.triangles) {
      std::array<std::array<float, 3>, 3> c{};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) c[i][j] = m.vertices_s[t[i]][j];
      std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());  // same winding
      std::array<float, 9> k{};
      for (int i = 0; i < 9; ++i) k[i] = c[i / 3][i % 3];
      out.insert(k);
    }
    return out;
  };
  CHECK(corners(*rich_back) == corners(*bare_back));
  CHECK(bare_back->intensity.empty());
  REQUIRE(rich_back->intensity.size() == rich_back->vertices_s.size());
  const Nearest nearest = nearestVertices(*rich_back, with->mesh);
  std::size_t wrong = 0;
  for (std::size_t v = 0; v < rich_back->vertices_s.size(); ++v)
    wrong += rich_back->intensity[v] != with->mesh.intensity[nearest.index[v]];
  CHECK(wrong == 0);
  // Intensities that are not whole numbers in [0, 65535] go as floats, exactly too.
  Mesh fractional = with->mesh;
  for (auto& v : fractional.intensity) v = v / 3.0f - 7.0f;
  const auto fraction_back = decodeDraco(encodeDraco(fractional, 0.001)->bytes, "fractional");
  REQUIRE(fraction_back.ok());
  const Nearest same = nearestVertices(*fraction_back, fractional);
  std::size_t off = 0;
  for (std::size_t v = 0; v < fraction_back->vertices_s.size(); ++v)
    off += fraction_back->intensity[v] != fractional.intensity[same.index[v]];
  CHECK(off == 0);
  // A mesh whose intensities do not match its vertices is refused.
  Mesh short_of_one = with->mesh;
  short_of_one.intensity.pop_back();
  const auto refused = encodeDraco(short_of_one, 0.001);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ErrorCode::kInvalid);
}

// A colour made of a point's position, at `bits` (8 or 16), so a vertex's
// colour names where it came from.
ta::Rgb colourOf(const Eigen::Vector3f& p, int bits) {
  const unsigned top = (1u << bits) - 1;
  const auto channel = [&](float v, float scale) {
    return static_cast<std::uint16_t>(static_cast<unsigned>(std::fabs(v) * scale) % (top + 1));
  };
  return {channel(p.x(), 997.0f), channel(p.y(), 1999.0f), channel(p.z(), 4001.0f)};
}

TEST_CASE(
    "a scan's colour rides to both meshes' vertices and through Draco exactly at 8 and 16 bits, "
    "a mesh without colour encoding to the bytes it did") {
  ta::sim::LidarParams lidar;
  lidar.target_points = 8000;
  ta::sim::ScanRequest request;
  request.rover = {42.0, 15.0, 0.0};
  auto sim = ta::sim::simulateScan(site(), request, lidar);
  REQUIRE(sim.ok());
  const ta::meshing::MeshingParams params;
  const auto plain = ta::meshing::meshScan(sim->scan, params);
  REQUIRE(plain.ok());
  const auto bare = encodeDraco(plain->mesh, 0.001);
  REQUIRE(bare.ok());
  for (const int bits : {8, 16}) {
    INFO(bits << "-bit colour");
    ta::Scan scan = sim->scan;
    scan.cloud.colour_bits = bits;
    for (const auto& p : scan.cloud.points_s) scan.cloud.colour.push_back(colourOf(p, bits));
    const auto with = ta::meshing::meshScan(scan, params);
    REQUIRE(with.ok());
    for (const auto* m : {&with->full_resolution, &with->mesh}) {
      REQUIRE(m->colour.size() == m->vertices_s.size());
      CHECK(m->colour_bits == bits);
      std::size_t wrong = 0;
      for (std::size_t v = 0; v < m->vertices_s.size(); ++v)
        wrong += m->colour[v] != colourOf(m->vertices_s[v], bits);
      CHECK(wrong == 0);
    }
    CHECK(with->mesh.vertices_s == plain->mesh.vertices_s);
    CHECK(with->mesh.triangles == plain->mesh.triangles);

    const auto rich = encodeDraco(with->mesh, 0.001);
    REQUIRE(rich.ok());
    Mesh stripped = with->mesh;
    stripped.colour.clear();
    stripped.colour_bits = 0;
    CHECK(encodeDraco(stripped, 0.001)->bytes == bare->bytes);
    CHECK(rich->bytes.size() > bare->bytes.size());
    const auto back = decodeDraco(rich->bytes, "rich");
    REQUIRE(back.ok());
    CHECK(back->colour_bits == bits);
    REQUIRE(back->colour.size() == back->vertices_s.size());
    CHECK(back->intensity.empty());
    const Nearest nearest = nearestVertices(*back, with->mesh);
    std::size_t wrong = 0;
    for (std::size_t v = 0; v < back->vertices_s.size(); ++v)
      wrong += back->colour[v] != with->mesh.colour[nearest.index[v]];
    CHECK(wrong == 0);

    // Intensity and colour together, each exact.
    Mesh both = with->mesh;
    for (const auto& p : both.vertices_s) both.intensity.push_back(intensityOf(p));
    const auto both_back = decodeDraco(encodeDraco(both, 0.001)->bytes, "both");
    REQUIRE(both_back.ok());
    REQUIRE(both_back->intensity.size() == both_back->vertexCount());
    REQUIRE(both_back->colour.size() == both_back->vertexCount());
    const Nearest same = nearestVertices(*both_back, both);
    std::size_t off = 0;
    for (std::size_t v = 0; v < both_back->vertexCount(); ++v) {
      off += both_back->intensity[v] != both.intensity[same.index[v]] ||
             both_back->colour[v] != both.colour[same.index[v]];
    }
    CHECK(off == 0);
  }
  // Colours that do not match the vertices, or of another depth, are refused.
  Mesh mismatched = plain->mesh;
  mismatched.colour.assign(mismatched.vertexCount() - 1, ta::Rgb{1, 2, 3});
  mismatched.colour_bits = 8;
  CHECK(encodeDraco(mismatched, 0.001).error().code == ErrorCode::kInvalid);
  mismatched.colour.push_back({1, 2, 3});
  mismatched.colour_bits = 12;
  CHECK(encodeDraco(mismatched, 0.001).error().code == ErrorCode::kInvalid);
}

TEST_CASE("decimation with the quantization budget reserved keeps max_error_m after Draco") {
  // DESIGN.md: every retained input point within max_error_m of the final
  // mesh, Draco quantization included.
  const double budget_m = 0.001;
  const ta::meshing::MeshedScan meshed = meshedSimulatorScan(budget_m);
  auto enc = encodeDraco(meshed.mesh, budget_m);
  REQUIRE(enc.ok());
  auto dec = decodeDraco(enc->bytes, "submap 3");
  REQUIRE(dec.ok());
  CHECK(ta::meshing::measureMaxError(meshed.full_resolution.vertices_s, *dec) <= 0.015);
}

TEST_CASE("the bound holds at every bit count, also where Draco's float rounding dominates") {
  // A jittered grid far from the origin (large |coordinates|, as a scan's far
  // end is), encoded at each bit count's own bound.
  Mesh mesh = gridMesh(16, 0.37);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> jitter(-0.1f, 0.1f);
  for (auto& v : mesh.vertices_s)
    v += Eigen::Vector3f(40.0f + jitter(rng), -25.0f + jitter(rng), jitter(rng));
  Eigen::Vector3f lo = mesh.vertices_s[0], hi = lo;
  float max_abs = 0;
  for (const auto& v : mesh.vertices_s) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    max_abs = std::max(max_abs, v.cwiseAbs().maxCoeff());
  }
  const double extent = (hi - lo).maxCoeff();
  for (int bits = 1; bits <= 22; ++bits) {
    const double bound = quantizationErrorBound(bits, extent, max_abs);
    auto enc = encodeDraco(mesh, bound);
    INFO("bits " << bits << " bound " << bound);
    REQUIRE(enc.ok());
    CHECK(enc->position_bits <= bits);
    CHECK(enc->quantization_error_m <= bound);
    auto dec = decodeDraco(enc->bytes, "submap 9");
    REQUIRE(dec.ok());
    CHECK(nearestVertices(mesh, *dec).max_distance_m <= enc->quantization_error_m);
    CHECK(nearestVertices(*dec, mesh).max_distance_m <= enc->quantization_error_m);
  }
}

TEST_CASE("encoding the same mesh twice gives identical bytes") {
  const Mesh mesh = gridMesh(20, 0.1);
  auto a = encodeDraco(mesh, 0.0005);
  const Mesh copy = mesh;
  auto b = encodeDraco(copy, 0.0005);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a->bytes == b->bytes);
  CHECK(a->position_bits == b->position_bits);
  CHECK(a->quantization_error_m == b->quantization_error_m);
}

TEST_CASE("positionBitsFor picks the fewest bits whose bound meets the budget") {
  for (const double extent : {0.01, 1.0, 50.0, 400.0}) {
    for (int bits = 1; bits <= 21; ++bits) {
      const double bound = quantizationErrorBound(bits, extent, extent);
      INFO("extent " << extent << " bits " << bits);
      auto exact = positionBitsFor(extent, bound);
      REQUIRE(exact.ok());
      CHECK(*exact == bits);
      auto tighter = positionBitsFor(extent, bound * (1 - 1e-9));
      REQUIRE(tighter.ok());
      CHECK(*tighter == bits + 1);
    }
  }
  // The bound is the quantization step's half-diagonal plus Draco's float
  // rounding, which at 16 bits over 50 m is a seventh of it.
  const double step = 50.0 / 65535;
  CHECK(quantizationErrorBound(16, 50.0, 50.0) >= std::sqrt(3.0) / 2 * step);
  CHECK(quantizationErrorBound(16, 50.0, 50.0) <= std::sqrt(3.0) / 2 * step * 1.15);
  // A budget as large as the mesh needs one bit; 1 mm over 50 m needs 16.
  CHECK(*positionBitsFor(1.0, 10.0) == 1);
  CHECK(*positionBitsFor(50.0, 0.001) == 16);
  // Coordinates far from the origin cost float precision, so bits.
  CHECK(*positionBitsFor(1.0, 1e-4, 300.0) > *positionBitsFor(1.0, 1e-4));
}

TEST_CASE(
    "positionBitsFor refuses budgets 22 bits cannot meet and non-finite or non-positive inputs") {
  const double nan = std::numeric_limits<double>::quiet_NaN(),
               inf = std::numeric_limits<double>::infinity();
  for (const auto& [extent, budget] : std::vector<std::pair<double, double>>{{50.0, 1e-9},
                                                                             {1e9, 1e-3},
                                                                             {0.0, 0.001},
                                                                             {-1.0, 0.001},
                                                                             {50.0, 0.0},
                                                                             {50.0, -0.001},
                                                                             {nan, 0.001},
                                                                             {50.0, nan},
                                                                             {inf, 0.001},
                                                                             {50.0, inf}}) {
    INFO("extent " << extent << " budget " << budget);
    auto bits = positionBitsFor(extent, budget);
    REQUIRE_FALSE(bits.ok());
    CHECK(bits.error().code == ErrorCode::kInvalid);
    CHECK(bits.error().where == "draco.quantization");
  }
  // 22 bits is the most offered (Draco's encoder is O(2^bits)).
  CHECK(*positionBitsFor(50.0, quantizationErrorBound(22, 50.0, 50.0)) == 22);
  CHECK_FALSE(positionBitsFor(50.0, quantizationErrorBound(22, 50.0, 50.0) * (1 - 1e-9)).ok());
  CHECK_FALSE(positionBitsFor(50.0, 0.001, -1.0).ok());
  CHECK_FALSE(positionBitsFor(50.0, 0.001, nan).ok());
  CHECK(positionBitsFor(50.0, 0.001, 0.0).ok());
}

TEST_CASE(
    "encodeDraco refuses empty meshes, bad indices, non-finite vertices and unmeetable budgets") {
  const Mesh good = gridMesh(3, 1.0);
  auto expectInvalid = [](const Mesh& m, double budget, const std::string& where) {
    auto enc = encodeDraco(m, budget);
    REQUIRE_FALSE(enc.ok());
    CHECK(enc.error().code == ErrorCode::kInvalid);
    CHECK(enc.error().where == where);
  };
  expectInvalid(Mesh{}, 0.001, "draco");
  Mesh no_triangles = good;
  no_triangles.triangles.clear();
  expectInvalid(no_triangles, 0.001, "draco");
  Mesh out_of_range = good;
  out_of_range.triangles[2][1] = static_cast<std::uint32_t>(good.vertexCount());
  expectInvalid(out_of_range, 0.001, "draco");
  Mesh repeated = good;
  repeated.triangles[0] = {1, 1, 2};
  expectInvalid(repeated, 0.001, "draco");
  Mesh not_finite = good;
  not_finite.vertices_s[4].y() = std::numeric_limits<float>::quiet_NaN();
  expectInvalid(not_finite, 0.001, "draco");
  expectInvalid(good, 1e-12, "draco.quantization");
  expectInvalid(good, 0.0, "draco.quantization");
}

TEST_CASE("decodeDraco names the caller's where for an empty string and non-Draco bytes") {
  for (const std::string& bytes : {std::string(), std::string("DRACO"),
                                   std::string("not a draco blob at all"), std::string(64, '\0')}) {
    auto dec = decodeDraco(bytes, "submap 17");
    REQUIRE_FALSE(dec.ok());
    CHECK(dec.error().code == ErrorCode::kCorrupt);
    CHECK(dec.error().where == "submap 17");
  }
}

TEST_CASE("decodeDraco refuses a blob whose header says point cloud") {
  auto enc = encodeDraco(gridMesh(6, 0.5), 0.001);
  REQUIRE(enc.ok());
  std::string bytes = enc->bytes;
  // Draco's header: "DRACO", major, minor, encoder type (0 point cloud, 1 mesh).
  REQUIRE(bytes.size() > 8);
  REQUIRE(bytes.substr(0, 5) == "DRACO");
  REQUIRE(bytes[7] == 1);
  bytes[7] = 0;
  auto dec = decodeDraco(bytes, "submap 4");
  REQUIRE_FALSE(dec.ok());
  CHECK(dec.error().code == ErrorCode::kCorrupt);
}

TEST_CASE("every truncation of a blob decodes to kCorrupt or a valid mesh") {
  auto enc = encodeDraco(gridMesh(10, 0.3), 0.001);
  REQUIRE(enc.ok());
  const std::string& bytes = enc->bytes;
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    INFO("first " << n << " of " << bytes.size() << " bytes");
    requireCorruptOrValid(bytes.substr(0, n), "submap 5");
  }
}

TEST_CASE("a blob with any byte flipped decodes to kCorrupt or a valid mesh") {
  auto enc = encodeDraco(gridMesh(10, 0.3), 0.001);
  REQUIRE(enc.ok());
  const std::string& bytes = enc->bytes;
  for (std::size_t at = 0; at < bytes.size(); ++at) {
    for (const unsigned char mask : {0x01, 0x10, 0x80, 0xff}) {
      std::string flipped = bytes;
      flipped[at] = static_cast<char>(static_cast<unsigned char>(flipped[at]) ^ mask);
      INFO("byte " << at << " of " << bytes.size() << " xor " << static_cast<int>(mask));
      requireCorruptOrValid(flipped, "submap 6");
    }
  }
}

TEST_CASE(
    "a scan's blob truncated or with random bytes flipped decodes to kCorrupt or a valid mesh") {
  const ta::meshing::MeshedScan meshed = meshedSimulatorScan(0.0);
  auto enc = encodeDraco(meshed.mesh, 0.001);
  REQUIRE(enc.ok());
  for (std::size_t n = 0; n < enc->bytes.size(); n += 13) {
    INFO("first " << n << " of " << enc->bytes.size() << " bytes");
    requireCorruptOrValid(enc->bytes.substr(0, n), "submap 7");
  }
  std::mt19937 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    std::string corrupted = enc->bytes;
    const int flips = 1 + trial % 4;
    for (int k = 0; k < flips; ++k) {
      std::uniform_int_distribution<std::size_t> at(0, corrupted.size() - 1);
      corrupted[at(rng)] ^= static_cast<char>(1 + rng() % 255);
    }
    INFO("trial " << trial);
    requireCorruptOrValid(corrupted, "submap 7");
  }
}

TEST_CASE("random bytes, with and without a Draco header, decode to kCorrupt or a valid mesh") {
  auto enc = encodeDraco(gridMesh(4, 0.5), 0.001);
  REQUIRE(enc.ok());
  const std::string header = enc->bytes.substr(0, 11);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 2000; ++trial) {
    const std::size_t n = rng() % 300;
    std::string bytes(n, '\0');
    for (auto& b : bytes) b = static_cast<char>(rng() & 0xff);
    if (trial % 2 == 1) bytes = header + bytes;
    INFO("trial " << trial);
    requireCorruptOrValid(bytes, "submap 8");
  }
}
