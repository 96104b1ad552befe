#include "ta/storage/export.hpp"

#include <catch2/catch.hpp>
#include <cmath>

#include "storage/fixtures.hpp"
#include "ta/core/dem_grid.hpp"

using ta::test::addSquare;
using ta::test::poseAt;

namespace {

// A flat DEM at 5 m over x in [0, 8], y in [-3, 3], 1 m cells.
ta::DemGrid flatDem() {
  ta::DemGrid g;
  g.x0_m = 0;
  g.y0_m = -3;
  g.cell_m = 1;
  g.ncols = 8;
  g.nrows = 6;
  g.heights_m.assign(48, 5.0f);
  return g;
}

float cellAt(const ta::storage::FusedDem& f, double x, double y) {
  const auto col = static_cast<std::size_t>((x - f.grid.x0_m) / f.grid.cell_m);
  const auto row = static_cast<std::size_t>((y - f.grid.y0_m) / f.grid.cell_m);
  return f.grid.at(col, row);
}

}  // namespace

TEST_CASE("fuseDem takes the locally finest submap, ties to the newest, then the DEM, then nodata",
          "[backends]") {
  auto atlas = ta::test::memoryAtlas();
  // Squares lie 2 m ahead of the sensor and 0.5 m below it (fixtures.hpp).
  addSquare(*atlas, 1, poseAt(0, 0, 0.5), 4.0);  // x 2..6, y -2..2, z 0, coarse
  addSquare(*atlas, 2, poseAt(1, 0, 1.5), 1.0);  // x 3..4, y -0.5..0.5, z 1, fine
  addSquare(*atlas, 3, poseAt(0, 5, 0.5), 2.0);  // x 2..4, y 4..6, z 0
  addSquare(*atlas, 4, poseAt(0, 5, 0.7), 2.0);  // the same place 0.2 m higher, newer
  REQUIRE(atlas->importDem(flatDem(), "flat").ok());

  ta::storage::FusedDemRequest request{0, -3, 9, 7, 0.5};
  auto fused = ta::storage::fuseDem(*atlas, request);
  REQUIRE(fused.ok());
  CHECK(fused->grid.ncols == 18);
  CHECK(fused->grid.nrows == 20);
  CHECK(cellAt(*fused, 3.3, 0.2) == Approx(1.0).margin(1e-3));  // both cover: the fine one
  CHECK(cellAt(*fused, 5.3, 1.3) == Approx(0.0).margin(1e-3));  // only the coarse one
  CHECK(cellAt(*fused, 3.3, 5.3) == Approx(0.2).margin(1e-3));  // a tie: the newer
  CHECK(cellAt(*fused, 0.3, 0.3) == 5.0f);                      // no submap: the DEM
  CHECK(std::isnan(cellAt(*fused, 8.7, 0.3)));                  // past the DEM: nodata
  CHECK(std::isnan(cellAt(*fused, 0.3, 6.3)));
  CHECK(fused->submaps_used == 3);
  CHECK(fused->cells_from_submaps + fused->cells_from_dem + fused->cells_nodata == 18 * 20);
  // The coarse square is 8 x 8 cells, 2 x 2 of them the fine one's; the pair
  // at y 4..6 another 4 x 4.
  CHECK(fused->cells_from_submaps == 64 + 16);

  request.cell_m = 0;
  CHECK(ta::storage::fuseDem(*atlas, request).error().where == "cell_m");
  request = {0, 0, -1, 1, 0.5};
  CHECK(ta::storage::fuseDem(*atlas, request).error().where == "bbox");
  request = {0, 0, 1e5, 1e5, 1e-3};
  CHECK(ta::storage::fuseDem(*atlas, request).error().code == ta::ErrorCode::kTooLarge);
}

TEST_CASE("exportRegionMesh merges the selected submaps in W and clips them to the box",
          "[backends]") {
  auto atlas = ta::test::memoryAtlas();
  addSquare(*atlas, 1, poseAt(0, 0), 4.0);
  addSquare(*atlas, 2, poseAt(10, 0), 1.0, "rover-2");
  ta::storage::RegionQuery all;
  all.box = ta::storage::Box3::of2d(-100, -100, 100, 100);
  auto merged = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(merged.ok());
  CHECK(merged->submaps.size() == 2);
  CHECK(merged->mesh.triangleCount() == 4);
  CHECK(merged->mesh.vertexCount() == 8);
  CHECK(merged->mesh.vertices[4].x() == Approx(12.0));  // the second square, in W

  ta::storage::RegionQuery rover2 = all;
  rover2.rover_id = "rover-2";
  auto only = ta::storage::exportRegionMesh(*atlas, rover2, false);
  REQUIRE(only.ok());
  CHECK(only->submaps.size() == 1);

  ta::storage::RegionQuery part;
  part.box = ta::storage::Box3::of2d(3, -1, 5, 1);
  auto clipped = ta::storage::exportRegionMesh(*atlas, part, true);
  REQUIRE(clipped.ok());
  double area = 0;
  for (const auto& t : clipped->mesh.triangles) {
    const auto& a = clipped->mesh.vertices[t[0]];
    const auto& b = clipped->mesh.vertices[t[1]];
    const auto& c = clipped->mesh.vertices[t[2]];
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  CHECK(area == Approx(4.0));

  auto glb = ta::storage::encodeExportGlb(*clipped, true, 0.001);
  REQUIRE(glb.ok());
  CHECK(glb->bytes.find("\"_CLASS\"") != std::string::npos);
  CHECK(glb->bytes.find("\"_SLOPE_DEG\"") != std::string::npos);

  ta::storage::RegionQuery nowhere;
  nowhere.box = ta::storage::Box3::of2d(50, 50, 60, 60);
  CHECK(ta::storage::exportRegionMesh(*atlas, nowhere, false).error().code ==
        ta::ErrorCode::kNotFound);
  CHECK(ta::storage::exportRegionMesh(*atlas, {}, true).error().where == "bbox");
}

TEST_CASE(
    "a submap's intensity is exported with its vertices, in PLY and GLB, interpolated along a "
    "clip, NaN in PLY where a submap had none",
    "[backends]") {
  auto atlas = ta::test::memoryAtlas();
  const ta::Scan scan = ta::test::tinyScan(1, poseAt(0, 0));
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  ta::meshing::MeshedScan meshed = ta::test::squareMeshed(4.0);  // x 2..6, y -2..2
  meshed.mesh.intensity = {100, 200, 300, 400};
  meshed.full_resolution.intensity = meshed.mesh.intensity;
  REQUIRE(atlas->storeSubmap(ta::test::sourceOf(scan), meshed).ok());

  ta::storage::RegionQuery all;
  all.box = ta::storage::Box3::of2d(-100, -100, 100, 100);
  auto whole = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(whole.ok());
  const auto& m = whole->mesh;
  REQUIRE(m.vertex_intensity.size() == m.vertexCount());
  // Each vertex keeps its own value, wherever Draco put it.
  for (std::size_t i = 0; i < m.vertexCount(); ++i) {
    const bool far_x = m.vertices[i].x() > 4, far_y = m.vertices[i].y() > 0;
    CHECK(m.vertex_intensity[i] == (far_x ? (far_y ? 300.0f : 200.0f) : (far_y ? 400.0f : 100.0f)));
  }
  const auto ply = ta::storage::encodeExportMesh(*whole, ta::storage::ExportFormat::kPly, {});
  REQUIRE(ply.ok());
  CHECK(ply->find("property float intensity") != std::string::npos);
  for (const auto format :
       {ta::storage::ExportFormat::kGlb, ta::storage::ExportFormat::kGlbPlain}) {
    const auto glb = ta::storage::encodeExportMesh(*whole, format, {});
    REQUIRE(glb.ok());
    CHECK(glb->find("\"_INTENSITY\"") != std::string::npos);
  }

  // Cut at x = 4 (half way): the new corners take the mean of their edge's ends.
  ta::storage::RegionQuery half;
  half.box = ta::storage::Box3::of2d(0, -10, 4, 10);
  auto clipped = ta::storage::exportRegionMesh(*atlas, half, true);
  REQUIRE(clipped.ok());
  const auto& c = clipped->mesh;
  REQUIRE(c.vertex_intensity.size() == c.vertexCount());
  for (std::size_t i = 0; i < c.vertexCount(); ++i) {
    if (c.vertices[i].x() != Approx(4.0)) continue;
    // The bottom edge (100 to 200), the diagonal (100 to 300), the top edge (400 to 300).
    const double y = c.vertices[i].y();
    CHECK(c.vertex_intensity[i] == Approx(y < -1 ? 150.0 : y < 1 ? 200.0 : 350.0));
  }

  // A second submap without intensity: NaN at its vertices, and no GLB attribute.
  addSquare(*atlas, 2, poseAt(10, 0), 1.0);
  auto mixed = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(mixed.ok());
  REQUIRE(mixed->mesh.vertex_intensity.size() == mixed->mesh.vertexCount());
  std::size_t none = 0;
  for (const float v : mixed->mesh.vertex_intensity) none += std::isnan(v);
  CHECK(none == 4);
  CHECK_FALSE(mixed->mesh.intensityEverywhere());
  const auto glb = ta::storage::encodeExportMesh(*mixed, ta::storage::ExportFormat::kGlb, {});
  REQUIRE(glb.ok());
  CHECK(glb->find("\"_INTENSITY\"") == std::string::npos);
}

TEST_CASE(
    "a submap's colour is exported with its vertices at its depth, in PLY and GLB, interpolated "
    "along a clip, widened to 16 bits beside a 16-bit submap and left out beside one without",
    "[backends]") {
  auto atlas = ta::test::memoryAtlas();
  const ta::Scan scan = ta::test::tinyScan(1, poseAt(0, 0));
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  ta::meshing::MeshedScan meshed = ta::test::squareMeshed(4.0);  // x 2..6, y -2..2
  meshed.mesh.colour = {{10, 20, 30}, {110, 120, 130}, {210, 220, 230}, {250, 0, 90}};
  meshed.mesh.colour_bits = 8;
  meshed.full_resolution.colour = meshed.mesh.colour;
  meshed.full_resolution.colour_bits = 8;
  REQUIRE(atlas->storeSubmap(ta::test::sourceOf(scan), meshed).ok());

  ta::storage::RegionQuery all;
  all.box = ta::storage::Box3::of2d(-100, -100, 100, 100);
  auto whole = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(whole.ok());
  const auto& m = whole->mesh;
  REQUIRE(m.vertex_colour.size() == m.vertexCount());
  CHECK(m.colour_bits == 8);
  CHECK(m.colourEverywhere());
  for (std::size_t i = 0; i < m.vertexCount(); ++i) {
    const bool far_x = m.vertices[i].x() > 4, far_y = m.vertices[i].y() > 0;
    const ta::Rgb want = far_x ? (far_y ? ta::Rgb{210, 220, 230} : ta::Rgb{110, 120, 130})
                               : (far_y ? ta::Rgb{250, 0, 90} : ta::Rgb{10, 20, 30});
    CHECK(m.vertex_colour[i] == want);
  }
  const auto ply = ta::storage::encodeExportMesh(*whole, ta::storage::ExportFormat::kPly, {});
  REQUIRE(ply.ok());
  CHECK(ply->find("property uchar red\nproperty uchar green\nproperty uchar blue\n") !=
        std::string::npos);
  for (const auto format :
       {ta::storage::ExportFormat::kGlb, ta::storage::ExportFormat::kGlbPlain}) {
    const auto glb = ta::storage::encodeExportMesh(*whole, format, {});
    REQUIRE(glb.ok());
    CHECK(glb->find("\"COLOR_0\"") != std::string::npos);
  }

  // Cut at x = 4: the new corners take the rounded mean of their edge's ends.
  ta::storage::RegionQuery half;
  half.box = ta::storage::Box3::of2d(0, -10, 4, 10);
  auto clipped = ta::storage::exportRegionMesh(*atlas, half, true);
  REQUIRE(clipped.ok());
  const auto& c = clipped->mesh;
  REQUIRE(c.vertex_colour.size() == c.vertexCount());
  std::size_t cut = 0;
  for (std::size_t i = 0; i < c.vertexCount(); ++i) {
    if (c.vertices[i].x() != Approx(4.0)) continue;
    ++cut;
    const double y = c.vertices[i].y();
    // The bottom edge, the diagonal (first to third corner), the top edge.
    const ta::Rgb want = y < -1  ? ta::Rgb{60, 70, 80}
                         : y < 1 ? ta::Rgb{110, 120, 130}
                                 : ta::Rgb{230, 110, 160};
    CHECK(c.vertex_colour[i] == want);
  }
  CHECK(cut == 3);

  // Beside a 16-bit submap every channel is 16 bits, the 8-bit ones x 257.
  ta::meshing::MeshedScan deep = ta::test::squareMeshed(1.0);
  deep.mesh.colour.assign(deep.mesh.vertexCount(), ta::Rgb{1000, 40000, 65535});
  deep.mesh.colour_bits = 16;
  deep.full_resolution.colour = deep.mesh.colour;
  deep.full_resolution.colour_bits = 16;
  const ta::Scan scan2 = ta::test::tinyScan(2, poseAt(10, 0));
  REQUIRE(atlas->enqueueScan(scan2, 2).ok());
  REQUIRE(atlas->storeSubmap(ta::test::sourceOf(scan2), deep).ok());
  auto both = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(both.ok());
  CHECK(both->mesh.colour_bits == 16);
  REQUIRE(both->mesh.colourEverywhere());
  std::size_t widened = 0, kept = 0;
  for (std::size_t i = 0; i < both->mesh.vertexCount(); ++i) {
    const ta::Rgb& v = both->mesh.vertex_colour[i];
    if (both->mesh.vertices[i].x() > 8) {
      kept += v == ta::Rgb{1000, 40000, 65535};
    } else {
      widened += v == ta::Rgb{10 * 257, 20 * 257, 30 * 257} ||
                 v == ta::Rgb{250 * 257, 0, 90 * 257} || v[0] == 110 * 257 || v[0] == 210 * 257;
    }
  }
  CHECK(kept == 4);
  CHECK(widened == 4);
  const auto ply16 = ta::storage::encodeExportMesh(*both, ta::storage::ExportFormat::kPly, {});
  REQUIRE(ply16.ok());
  CHECK(ply16->find("property ushort red\n") != std::string::npos);

  // A third submap without colour: no colour exported at all.
  addSquare(*atlas, 3, poseAt(20, 0), 1.0);
  auto mixed = ta::storage::exportRegionMesh(*atlas, all, false);
  REQUIRE(mixed.ok());
  CHECK_FALSE(mixed->mesh.colourEverywhere());
  const auto mixed_ply = ta::storage::encodeExportMesh(*mixed, ta::storage::ExportFormat::kPly, {});
  REQUIRE(mixed_ply.ok());
  CHECK(mixed_ply->find("property ushort red") == std::string::npos);
  const auto glb = ta::storage::encodeExportMesh(*mixed, ta::storage::ExportFormat::kGlb, {});
  REQUIRE(glb.ok());
  CHECK(glb->find("\"COLOR_0\"") == std::string::npos);
}
