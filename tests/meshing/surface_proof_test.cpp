#include "ta/meshing/surface_proof.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <random>
#include <utility>

#include "sim/site_fixture.hpp"
#include "support/scenes.hpp"
#include "support/surface_sampler.hpp"
#include "surface_proof_pieces.hpp"
#include "ta/meshing/decimate.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"

namespace {

using ta::Mesh;
using ta::meshing::proveSurfaceBound;
using ta::meshing::SurfaceProofParams;
using ta::testing::sampleSurfaceDistance;

// The triangles of `mesh` seen at more than `min_deg` incidence from S's
// origin (the angle between the ray to the centroid and the normal), with
// longest edge at most max_edge_m, with all of mesh's vertices: chosen by geometry alone, not by
// the proof.
Mesh grazingPart(const Mesh& mesh, double min_deg, double max_edge_m) {
  Mesh out;
  out.vertices_s = mesh.vertices_s;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>(),
                          b = mesh.vertices_s[t[1]].cast<double>(),
                          c = mesh.vertices_s[t[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized(),
                          ray = ((a + b + c) / 3).normalized();
    const double incidence = std::acos(std::min(1.0, std::abs(n.dot(ray)))) * 180 / M_PI;
    const double longest = std::max({(a - b).norm(), (b - c).norm(), (c - a).norm()});
    if (incidence > min_deg && longest <= max_edge_m) out.triangles.push_back(t);
  }
  return out;
}

// Ground 20-45 m away: a 1.5 m mast, the raster's 3 deg of elevation just
// below the horizon (and the campaign's poses seen so: surface_bench --grazing).
ta::sim::LidarParams grazingLidar() {
  ta::sim::LidarParams lidar;
  lidar.target_points = 5000;
  lidar.mast_height_m = 1.5;
  lidar.sensor_pitch_deg = -3.0;
  lidar.vfov_deg = 3.0;
  lidar.hfov_deg = 30;
  return lidar;
}

ta::sim::ScanRequest grazingRequest() {
  ta::sim::ScanRequest request;
  request.rover = {4.0, 8.0, 20.0};
  return request;
}

// The grazing scan's full-resolution mesh and its decimation with only the
// points bounded, some of whose triangles stray over the bound.
std::pair<Mesh, Mesh> grazingStrays() {
  auto sim = ta::sim::simulateScan(ta::test::defaultSite(), grazingRequest(), grazingLidar());
  REQUIRE(sim.ok());
  ta::meshing::MeshingParams meshing;
  meshing.decimation.target_ratio = 0;  // the reference alone
  auto full = ta::meshing::meshScan(sim->scan, meshing);
  REQUIRE(full.ok());
  Mesh decimated;
  REQUIRE(ta::meshing::decimate(full->full_resolution, decimated, ta::meshing::DecimationParams{})
              .ok());
  return {std::move(full->full_resolution), std::move(decimated)};
}

}  // namespace

TEST_CASE(
    "on grazing ground the collapse loop's surface check leaves the proof a small part of the "
    "triangles the points-only decimation leaves unproven") {
  const auto [reference, one_way] = grazingStrays();
  Mesh checked;
  ta::meshing::DecimationParams with_check;
  with_check.surface_check = true;
  const auto report = ta::meshing::decimate(reference, checked, with_check);
  REQUIRE(report.ok());
  const auto unproven_one_way = proveSurfaceBound(one_way, reference, {}).unproven_triangles.size();
  const auto checked_proof = proveSurfaceBound(checked, reference, {});
  const auto unproven_checked = checked_proof.unproven_triangles.size();
  INFO("unproven: points only " << unproven_one_way << " of " << one_way.triangles.size()
                                << ", with the check " << unproven_checked << " of "
                                << checked.triangles.size() << " (ratio " << report->achieved_ratio
                                << ")");
  CHECK(unproven_one_way >= 20);
  CHECK(10 * unproven_checked <= unproven_one_way);
  // The check refuses collapses, not the scan: most of the target is kept.
  CHECK(report->achieved_ratio > 0.8);
  CHECK(report->measured_max_error_m <= report->bound_m);
}

TEST_CASE(
    "grazing ground seen from a 1.5 m mast strays over 15 mm when only the points are bounded, and "
    "both ways holds the whole surface within the bound") {
  auto sim = ta::sim::simulateScan(ta::test::defaultSite(), grazingRequest(), grazingLidar());
  REQUIRE(sim.ok());

  // Direction (a) alone: the final surface strays (the sampler finds it on
  // the grazing triangles, chosen by geometry alone).
  ta::meshing::MeshingParams points_only;
  points_only.prove_surface = false;
  auto one_way = ta::meshing::meshScan(sim->scan, points_only);
  REQUIRE(one_way.ok());
  CHECK(one_way->report.decimation.measured_max_error_m <= one_way->report.decimation.bound_m);
  const Mesh part = grazingPart(one_way->mesh, 85, 0.6);
  const auto strayed = sampleSurfaceDistance(part, one_way->full_resolution, 0.005);
  const auto found = proveSurfaceBound(one_way->mesh, one_way->full_resolution, {});
  INFO("one way: sampler " << strayed.max_m << " over 15 mm at " << strayed.over << " of "
                           << strayed.samples << "; attained " << found.attained_m << " proven "
                           << found.proven_m);
  CHECK(strayed.max_m > 0.015);
  CHECK(found.proven_m >= strayed.max_m);
  CHECK(found.attained_m > 0.015);
  CHECK_FALSE(found.unproven_triangles.empty());

  // Both ways: the collapse loop's check, the proof, and a repair if needed.
  ta::meshing::MeshingParams params;
  params.prove_surface = true;
  auto both = ta::meshing::meshScan(sim->scan, params);
  REQUIRE(both.ok());
  const auto& d = both->report.decimation;
  const auto sampled =
      sampleSurfaceDistance(grazingPart(both->mesh, 85, 0.6), both->full_resolution, 0.005);
  INFO("both ways: repairs " << d.surface_repairs << " kept " << d.surface_kept_vertices
                             << ", ratio " << d.achieved_ratio << ", attained "
                             << d.surface_error_attained_m << " proven " << d.surface_error_proven_m
                             << " sampler " << sampled.max_m);
  CHECK(d.surface_triangles_unproven == 0);
  CHECK(d.surface_error_proven_m <= d.bound_m);
  CHECK(sampled.max_m <= d.surface_error_proven_m);
  CHECK(d.measured_max_error_m <= d.bound_m);
  // Where a seventh of the one-way triangles stray, the collapse loop's
  // check keeps most of the target.
  CHECK(d.achieved_ratio > 0.85);
}

TEST_CASE(
    "on campaign poses seen grazing the repair runs where the collapse loop's check leaves a "
    "triangle unproven, and every scan ends within the bound") {
  // The campaign's first poses from a 1.5 m mast pitched 3 deg down
  // (surface_bench --grazing): the check leaves a few triangles on some.
  ta::sim::CampaignParams campaign;
  campaign.scan_count = 6;
  campaign.lidar = grazingLidar();
  std::size_t repaired = 0;
  for (std::size_t i = 0; i < campaign.scan_count; ++i) {
    auto sim = ta::sim::simulateCampaignScan(ta::test::defaultSite(), campaign, i);
    REQUIRE(sim.ok());
    ta::meshing::MeshingParams params;
    params.prove_surface = true;
    auto both = ta::meshing::meshScan(sim->sim.scan, params);
    REQUIRE(both.ok());
    const auto& d = both->report.decimation;
    // (The sampler at 5 mm over these 20-45 m of ground would take minutes;
    // the tests above hold it to the proof.)
    INFO("scan " << i << ": repairs " << d.surface_repairs << " kept " << d.surface_kept_vertices
                 << ", ratio " << d.achieved_ratio << ", proven " << d.surface_error_proven_m);
    CHECK(d.surface_triangles_unproven == 0);
    CHECK(d.surface_error_proven_m <= d.bound_m);
    CHECK(d.measured_max_error_m <= d.bound_m);
    repaired += d.surface_repairs > 0;
  }
  CHECK(repaired > 0);
}

TEST_CASE("the surface proof of a decimated plane is near zero and within 1 mm of the sampler") {
  namespace tt = ta::scenes;
  tt::Raster raster = tt::squareRaster(20, 10, 1.0, -30);
  const tt::ScenePoints points = tt::scan(tt::tiltedPlane(10, 0.5), raster);
  REQUIRE(points.size() > 200);
  auto meshed = ta::meshing::meshScan(ta::scenes::sceneScan(points, 0.5), {});
  REQUIRE(meshed.ok());
  SurfaceProofParams params;
  params.refine_rounds = 3;  // the figure, refined toward what is attained
  params.max_depth = 16;
  params.max_pieces_per_triangle = 1u << 20;
  const auto proof = proveSurfaceBound(meshed->mesh, meshed->full_resolution, params);
  const auto sampled = sampleSurfaceDistance(meshed->mesh, meshed->full_resolution, 0.005);
  INFO("attained " << proof.attained_m << " proven " << proof.proven_m << " sampler "
                   << sampled.max_m << " pieces " << proof.pieces);
  CHECK(sampled.max_m < 1e-3);
  CHECK(proof.attained_m < 1e-3);
  CHECK(sampled.max_m <= proof.proven_m);
  CHECK(proof.proven_m <= sampled.max_m + 1e-3);
  CHECK(proof.unproven_triangles.empty());
}

namespace {

// A reference fold (a V opening away from the sensor along +x, its crease at
// x = 10) and final triangles with corners on it.
Mesh foldReference(double depth_m) {
  Mesh m;
  m.vertices_s = {{10.0f + static_cast<float>(depth_m), -0.5f, -0.5f},
                  {10.0f + static_cast<float>(depth_m), 0.5f, -0.5f},
                  {10.0f, -0.5f, 0.0f},
                  {10.0f, 0.5f, 0.0f},
                  {10.0f + static_cast<float>(depth_m), -0.5f, 0.5f},
                  {10.0f + static_cast<float>(depth_m), 0.5f, 0.5f}};
  m.triangles = {{0, 1, 3}, {0, 3, 2}, {2, 3, 5}, {2, 5, 4}};
  return m;
}

void requireTight(const Mesh& final_mesh, const Mesh& reference) {
  SurfaceProofParams params;
  params.refine_rounds = 3;  // the figure, refined toward what is attained
  params.max_pieces_per_triangle = 1u << 18;
  const auto proof = proveSurfaceBound(final_mesh, reference, params);
  const auto sampled = sampleSurfaceDistance(final_mesh, reference, 0.001);
  INFO("attained " << proof.attained_m << " proven " << proof.proven_m << " sampler "
                   << sampled.max_m << " pieces " << proof.pieces);
  CHECK(sampled.max_m <= proof.proven_m);
  CHECK(proof.proven_m <= sampled.max_m + 1e-3);
  CHECK(proof.attained_m <= proof.proven_m);
}

}  // namespace

TEST_CASE("a final triangle bridging a reference fold is proven within 1 mm of the sampler") {
  const Mesh reference = foldReference(0.1);
  Mesh final_mesh;
  final_mesh.vertices_s = reference.vertices_s;
  final_mesh.triangles = {{0, 1, 5}};  // in the plane x = 10.1, ~10 cm behind the crease
  requireTight(final_mesh, reference);
  const auto proof = proveSurfaceBound(final_mesh, reference, {});
  CHECK(proof.attained_m > 0.09);
  CHECK(proof.unproven_triangles == std::vector<std::uint32_t>{0});
}

TEST_CASE("random final triangles over a random rough wall are proven within 1 mm of the sampler") {
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> bump(-0.02, 0.02);
  // A 13 x 13 grid wall facing the sensor at x ~ 8 m, 5 cm spacing, rough by +-2 cm.
  Mesh reference;
  constexpr int kN = 13;
  for (int i = 0; i < kN; ++i) {
    for (int j = 0; j < kN; ++j) {
      reference.vertices_s.emplace_back(static_cast<float>(8.0 + bump(rng)),
                                        static_cast<float>(-0.3 + 0.05 * j),
                                        static_cast<float>(0.3 - 0.05 * i));
    }
  }
  for (std::uint32_t i = 0; i + 1 < kN; ++i) {
    for (std::uint32_t j = 0; j + 1 < kN; ++j) {
      const std::uint32_t a = i * kN + j, b = a + 1, c = a + kN, d = c + 1;
      reference.triangles.push_back({a, c, b});
      reference.triangles.push_back({b, c, d});
    }
  }
  std::uniform_int_distribution<int> cell(0, kN - 1);
  for (int trial = 0; trial < 4; ++trial) {
    Mesh final_mesh;
    final_mesh.vertices_s = reference.vertices_s;
    const auto pick = [&] { return static_cast<std::uint32_t>(cell(rng) * kN + cell(rng)); };
    std::uint32_t a = pick(), b = pick(), c = pick();
    while (b == a) b = pick();
    while (c == a || c == b) c = pick();
    final_mesh.triangles = {{a, b, c}};
    requireTight(final_mesh, reference);
  }
}

TEST_CASE("a flat grid below the sensor, decimated to a few triangles, is proven near zero") {
  Mesh grid;
  constexpr int kN = 21;
  for (int j = 0; j < kN; ++j) {
    for (int i = 0; i < kN; ++i)
      grid.vertices_s.push_back({2.0f + 0.1f * i, -1.0f + 0.1f * j, -0.5f});
  }
  for (int j = 0; j + 1 < kN; ++j) {
    for (int i = 0; i + 1 < kN; ++i) {
      const auto v = static_cast<std::uint32_t>(j * kN + i);
      grid.triangles.push_back({v, v + 1, v + kN + 1});
      grid.triangles.push_back({v, v + kN + 1, v + kN});
    }
  }
  Mesh decimated;
  REQUIRE(ta::meshing::decimate(grid, decimated, {0.95, 0.015, 0.0}).ok());
  const auto proof = proveSurfaceBound(decimated, grid, {});
  // A plane: every sample is on it, so a coarse spacing keeps the test short under ASan.
  const auto sampled = sampleSurfaceDistance(decimated, grid, 0.02);
  INFO("triangles " << decimated.triangles.size() << " attained " << proof.attained_m << " proven "
                    << proof.proven_m << " sampler " << sampled.max_m);
  CHECK(sampled.max_m < 1e-4);
  CHECK(proof.proven_m < 1e-3);
  CHECK(proof.unproven_triangles.empty());
}

TEST_CASE("a final triangle spanning a hole whose rim meets it only at its corners is not proven") {
  // A wall at x = 10, a 5 cm grid, with every grid triangle that meets the
  // inside of the final triangle ABC removed: the hole holds ABC whole and
  // its rim touches ABC at A, B and C alone (no grid point lies on a side).
  constexpr int kN = 41;  // grid i, j in [-20, 20]
  const auto id = [](int i, int j) { return static_cast<std::uint32_t>((j + 20) * kN + (i + 20)); };
  Mesh reference;
  for (int j = -20; j <= 20; ++j) {
    for (int i = -20; i <= 20; ++i)
      reference.vertices_s.push_back(
          {10.0f, 0.05f * static_cast<float>(i), 0.05f * static_cast<float>(j)});
  }
  const std::array<Eigen::Vector2d, 3> abc = {Eigen::Vector2d(0, 10), Eigen::Vector2d(-7, -3),
                                              Eigen::Vector2d(9, -4)};
  // Whether the open triangle (p, q, r) of grid units meets ABC's inside:
  // some point of it strictly inside, tried on a fine lattice of each.
  const auto inside = [&](const Eigen::Vector2d& x) {
    const auto side = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                         const Eigen::Vector2d& p) {
      return (b - a).x() * (p - a).y() - (b - a).y() * (p - a).x();
    };
    const double s0 = side(abc[0], abc[1], x), s1 = side(abc[1], abc[2], x),
                 s2 = side(abc[2], abc[0], x);
    return (s0 > 0 && s1 > 0 && s2 > 0) || (s0 < 0 && s1 < 0 && s2 < 0);
  };
  const auto meets = [&](const Eigen::Vector2d& p, const Eigen::Vector2d& q,
                         const Eigen::Vector2d& r) {
    for (int u = 1; u < 20; ++u) {
      for (int v = 1; u + v < 20; ++v) {
        if (inside(p + (q - p) * (u / 20.0) + (r - p) * (v / 20.0))) return true;
      }
    }
    return false;
  };
  for (int j = -20; j < 20; ++j) {
    for (int i = -20; i < 20; ++i) {
      const Eigen::Vector2d p(i, j), q(i + 1, j), r(i, j + 1), s(i + 1, j + 1);
      if (!meets(p, q, s))
        reference.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      if (!meets(p, s, r))
        reference.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  REQUIRE(reference.triangles.size() < 2u * 40 * 40 - 50);  // a hole of some size
  Mesh final_mesh;
  final_mesh.vertices_s = reference.vertices_s;
  final_mesh.triangles = {{id(0, 10), id(-7, -3), id(9, -4)}};
  for (auto& t : final_mesh.triangles) {
    // Wound as the reference, seen from S's origin.
    const Eigen::Vector3d a = final_mesh.vertices_s[t[0]].cast<double>(),
                          b = final_mesh.vertices_s[t[1]].cast<double>(),
                          c = final_mesh.vertices_s[t[2]].cast<double>();
    const auto& r = reference.triangles[0];
    const double facing = reference.vertices_s[r[0]].cast<double>().dot(
        reference.vertices_s[r[1]].cast<double>().cross(reference.vertices_s[r[2]].cast<double>()));
    if ((a.dot(b.cross(c)) > 0) != (facing > 0)) std::swap(t[1], t[2]);
  }
  const auto proof = proveSurfaceBound(final_mesh, reference, {});
  const auto sampled = sampleSurfaceDistance(final_mesh, reference, 0.005);
  INFO("attained " << proof.attained_m << " proven " << proof.proven_m << " sampler "
                   << sampled.max_m);
  CHECK(sampled.max_m > 0.1);
  CHECK(sampled.max_m <= proof.proven_m);
  CHECK(proof.unproven_triangles == std::vector<std::uint32_t>{0});
}

TEST_CASE("a proof through a cache takes the triangles proven before and gives the same figures") {
  auto meshed = ta::meshing::meshScan(
      ta::scenes::sceneScan(ta::scenes::scan(ta::scenes::tiltedPlane(10, 0.5),
                                             ta::scenes::squareRaster(20, 10, 1.0, -30)),
                            0.5),
      {});
  REQUIRE(meshed.ok());
  ta::meshing::SurfaceProofCache cache;
  const auto first = proveSurfaceBound(meshed->mesh, meshed->full_resolution, {}, &cache);
  REQUIRE(first.unproven_triangles.empty());
  CHECK(cache.size() == meshed->mesh.triangles.size());
  CHECK(cache.hits() == 0);
  const auto again = proveSurfaceBound(meshed->mesh, meshed->full_resolution, {}, &cache);
  CHECK(cache.hits() == meshed->mesh.triangles.size());
  CHECK(again.proven_m == first.proven_m);
  CHECK(again.attained_m == first.attained_m);
  CHECK(again.pieces == first.pieces);
  // A mesh that shares part of its triangles: only the others are proven anew.
  Mesh half = meshed->mesh;
  half.triangles.resize(half.triangles.size() / 2);
  const std::size_t hits = cache.hits();
  const auto part = proveSurfaceBound(half, meshed->full_resolution, {}, &cache);
  CHECK(cache.hits() - hits == half.triangles.size());
  CHECK(part.proven_m <= first.proven_m);
}

TEST_CASE(
    "refining the surface figure brings the proven value within a millimetre of the attained one "
    "and leaves the mesh as it was") {
  ta::sim::LidarParams lidar;
  lidar.target_points = 4000;
  auto sim = ta::sim::simulateScan(ta::test::defaultSite(), grazingRequest(), lidar);
  REQUIRE(sim.ok());
  ta::meshing::MeshingParams as_proven;
  ta::meshing::MeshingParams refined = as_proven;
  refined.surface_refine_rounds = 12;
  auto plain = ta::meshing::meshScan(sim->scan, as_proven);
  auto tight = ta::meshing::meshScan(sim->scan, refined);
  REQUIRE(plain.ok());
  REQUIRE(tight.ok());
  const auto& p = plain->report.decimation;
  const auto& t = tight->report.decimation;
  INFO("as proven: attained " << p.surface_error_attained_m << " proven "
                              << p.surface_error_proven_m << "; refined: attained "
                              << t.surface_error_attained_m << " proven "
                              << t.surface_error_proven_m);
  CHECK(tight->mesh.vertices_s == plain->mesh.vertices_s);
  CHECK(tight->mesh.triangles == plain->mesh.triangles);
  CHECK(t.surface_error_proven_m <= p.surface_error_proven_m);
  CHECK(t.surface_error_attained_m >= p.surface_error_attained_m);
  // Toward the tolerance (0.5 mm); a round stops short where a corner's
  // distance to its candidates is over the target but its exact one is not.
  CHECK(t.surface_error_proven_m - t.surface_error_attained_m <=
        2 * SurfaceProofParams{}.tolerance_m);
  // The gap was worth closing: without the rounds it is several millimetres.
  CHECK(p.surface_error_proven_m - p.surface_error_attained_m > 2e-3);
  // (A refined bound against the sampler: the plane, fold and rough-wall
  // tests above, which refine too.)
}

TEST_CASE("meshScan refuses a negative or huge surface_refine_rounds, naming it") {
  ta::sim::LidarParams lidar;
  lidar.target_points = 2000;
  auto sim = ta::sim::simulateScan(ta::test::defaultSite(), grazingRequest(), lidar);
  REQUIRE(sim.ok());
  for (const int rounds : {-1, 1001}) {
    ta::meshing::MeshingParams params;
    params.surface_refine_rounds = rounds;
    const auto meshed = ta::meshing::meshScan(sim->scan, params);
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().where == "surface_refine_rounds");
  }
}

TEST_CASE(
    "without its tight pass the proof leaves unproven what the first pass does, and proves the "
    "rest with the same figures") {
  const auto [reference, decimated] = grazingStrays();
  ta::meshing::SurfaceProofParams with_retry;
  ta::meshing::SurfaceProofParams first_only;
  first_only.retry_unproven = false;
  const auto both = proveSurfaceBound(decimated, reference, with_retry);
  const auto first = proveSurfaceBound(decimated, reference, first_only);
  REQUIRE(both.unproven_triangles.size() >= 1);
  REQUIRE(first.triangle_bounds_m.size() == both.triangle_bounds_m.size());
  for (std::size_t t = 0; t < both.triangle_bounds_m.size(); ++t) {
    INFO("triangle " << t);
    // The tight pass only ever lowers a figure, and only runs where the
    // first pass left one over the bound.
    CHECK(first.triangle_bounds_m[t] >= both.triangle_bounds_m[t]);
    if (first.triangle_bounds_m[t] <= with_retry.bound_m)
      CHECK(first.triangle_bounds_m[t] == both.triangle_bounds_m[t]);
  }
  CHECK(std::includes(first.unproven_triangles.begin(), first.unproven_triangles.end(),
                      both.unproven_triangles.begin(), both.unproven_triangles.end()));
}

TEST_CASE(
    "straight to the tight pass and without tight figures, the proof holds every triangle the "
    "whole proof holds, for fewer pieces, and its figures bound the sampler's") {
  const auto [reference, decimated] = grazingStrays();
  SurfaceProofParams whole;
  SurfaceProofParams quick;  // what a level's tight step asks
  quick.skip_first_pass = true;
  quick.tight_figures = false;
  const auto a = proveSurfaceBound(decimated, reference, whole);
  const auto b = proveSurfaceBound(decimated, reference, quick);
  REQUIRE(a.unproven_triangles.size() >= 1);
  REQUIRE(b.triangle_bounds_m.size() == a.triangle_bounds_m.size());
  Mesh held;
  held.vertices_s = decimated.vertices_s;
  double held_bound = 0;
  for (std::size_t t = 0; t < a.triangle_bounds_m.size(); ++t) {
    INFO("triangle " << t);
    if (a.triangle_bounds_m[t] <= whole.bound_m) CHECK(b.triangle_bounds_m[t] <= whole.bound_m);
    // The sampler where the figures differ (the rest are the whole
    // proof's, checked against it above).
    if (b.triangle_bounds_m[t] <= whole.bound_m &&
        b.triangle_bounds_m[t] != a.triangle_bounds_m[t]) {
      held.triangles.push_back(decimated.triangles[t]);
      held_bound = std::max(held_bound, b.triangle_bounds_m[t]);
    }
  }
  CHECK(std::includes(a.unproven_triangles.begin(), a.unproven_triangles.end(),
                      b.unproven_triangles.begin(), b.unproven_triangles.end()));
  CHECK(b.pieces < a.pieces);
  REQUIRE(held.triangles.size() >= 1);
  const auto sampled = sampleSurfaceDistance(held, reference, 0.005);
  INFO(held.triangles.size() << " of " << decimated.triangles.size()
                             << " with other figures, bound " << held_bound << ", sampler "
                             << sampled.max_m << "; pieces " << b.pieces << " against "
                             << a.pieces);
  CHECK(sampled.max_m <= held_bound);
}

TEST_CASE(
    "a final triangle over a hole the walk from its corners does not see across is not proven "
    "by the cells it reaches alone") {
  // A 0.2 m level's triangle of this scan: three full-resolution vertices
  // around a hole in a 7-8 m rock face, the surface's far side reached by
  // no walk from their fans. The cells the walk found cover 56 % of one of
  // its pieces; the proof once took them for all of it (0.137 m against
  // 0.223 m measured).
  const ta::Scan scan = ta::test::simulatedScan(4.0, 8.0, 240.0, 0.005, 8000);
  auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE(meshed.ok());
  const Mesh& full = meshed->full_resolution;
  Mesh one;
  for (const Eigen::Vector3f& near :
       {Eigen::Vector3f(8.055f, 0.100f, 0.857f), Eigen::Vector3f(7.342f, -0.366f, 0.736f),
        Eigen::Vector3f(7.386f, 0.000f, 0.786f)}) {
    const auto it = std::min_element(
        full.vertices_s.begin(), full.vertices_s.end(),
        [&](const auto& a, const auto& b) { return (a - near).norm() < (b - near).norm(); });
    REQUIRE((*it - near).norm() < 0.001);
    one.vertices_s.push_back(*it);
  }
  one.triangles = {{0, 1, 2}};
  const auto sampled = sampleSurfaceDistance(one, full, 0.002, 0.185);
  REQUIRE(sampled.max_m > 0.2);
  for (const bool tight : {false, true}) {
    INFO("tight pass " << tight);
    SurfaceProofParams params;
    params.bound_m = 0.185;
    params.retry_unproven = tight;
    const auto proof = proveSurfaceBound(one, full, params);
    CHECK(proof.triangle_bounds_m[0] >= sampled.max_m);
    CHECK(proof.unproven_triangles.size() == 1);
  }
}

TEST_CASE(
    "points against a large set of fixed triangles get, through its grid, the figures of going "
    "through every triangle") {
  namespace si = ta::meshing::surface_index;
  using si::Vec3;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> across(0, 20), up(-0.3, 0.3), small(-0.4, 0.4);
  // 3,000 triangles over 20 m x 20 m, a few decimetres each.
  std::vector<std::array<Vec3, 3>> triangles;
  si::TriangleSet set;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 a(across(rng), across(rng), up(rng));
    const Vec3 b = a + Vec3(small(rng), small(rng), 0.2 * small(rng));
    const Vec3 c = a + Vec3(small(rng), small(rng), 0.2 * small(rng));
    triangles.push_back({a, b, c});
    set.add(a, b, c);
  }
  std::size_t lowered = 0;
  for (int q = 0; q < 300; ++q) {
    // A small polygon, first against three triangles of its own (as a cell
    // against its ring), then against the set from those figures.
    const Vec3 at(across(rng), across(rng), up(rng));
    std::vector<Vec3> poly;
    for (int k = 0; k < 4; ++k)
      poly.push_back(at + 0.25 * Vec3(small(rng), small(rng), small(rng)));
    si::TriangleSet ring;
    for (int k = 0; k < 3; ++k) {
      ring.add(at + Vec3(small(rng), small(rng), 0.5), at + Vec3(small(rng), small(rng), 0.5),
               at + Vec3(small(rng), small(rng), 0.6));
    }
    std::vector<double> nearest;
    const double from = si::againstSet(ring, poly.data(), poly.size(), nearest);
    std::vector<double> expect_nearest = nearest;
    double expect_fixed = from;
    for (const auto& t : triangles) {
      double far = 0;
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const double d = si::pointTriangleDistance(poly[k], t[0], t[1], t[2]);
        expect_nearest[k] = std::min(expect_nearest[k], d);
        far = std::max(far, d);
      }
      expect_fixed = std::min(expect_fixed, far);
    }
    const double fixed = si::againstSetFrom(set, poly.data(), poly.size(), nearest, from);
    INFO("query " << q);
    CHECK(fixed == expect_fixed);
    CHECK(nearest == expect_nearest);
    lowered += fixed < from;
  }
  // The set mattered: it lowered most figures the ring left.
  CHECK(lowered > 150);
}
