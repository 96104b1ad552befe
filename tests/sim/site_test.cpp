#include "ta/sim/site.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "sim/site_fixture.hpp"
#include "support/temp_dir.hpp"
#include "ta/formats/files.hpp"
#include "ta/sim/dem.hpp"

namespace {

using ta::TerrainClass;
using ta::sim::Site;
using ta::sim::SiteParams;

using ta::test::defaultSite;

// Rocks of `zone` cover this share of the region's ground (ellipse areas).
double rockCoverage(const Site& site, TerrainClass zone, double area_m2) {
  double covered = 0;
  for (const auto& r : site.rocks()) {
    if (r.zone == zone) covered += std::numbers::pi * r.semi_major_m * r.semi_minor_m;
  }
  return covered / area_m2;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<double> numbers(const std::string& line) {
  std::vector<double> out;
  std::istringstream in(line);
  for (double v; in >> v;) out.push_back(v);
  return out;
}

}  // namespace

TEST_CASE("the Golombek-Rapp law has q(k) = 1.79 + 0.152 / k and covers k of the ground at D = 0") {
  const ta::sim::RockLaw few{0.02};
  const ta::sim::RockLaw many{0.18};
  CHECK(few.q() == Approx(1.79 + 0.152 / 0.02));
  CHECK(few.q() == Approx(9.39));
  CHECK(many.q() == Approx(2.634444).epsilon(1e-6));
  CHECK(few.cumulativeAreaFraction(0.0) == Approx(0.02));
  CHECK(many.cumulativeAreaFraction(0.0) == Approx(0.18));
  CHECK(many.cumulativeAreaFraction(0.5) == Approx(0.18 * std::exp(-0.5 * many.q())));
  // Cumulative: fewer big rocks than small ones, and a rockier site has more of every size.
  CHECK(many.cumulativeAreaFraction(1.0) < many.cumulativeAreaFraction(0.2));
  CHECK(many.cumulativeAreaFraction(0.3) > few.cumulativeAreaFraction(0.3));
}

TEST_CASE("the rocks of each zone cover the area the Golombek-Rapp law predicts") {
  const Site& site = defaultSite();
  const SiteParams& p = site.params();
  auto predicted = [&](double k) {
    const ta::sim::RockLaw law{k};
    return law.cumulativeAreaFraction(p.rock_min_diameter_m) -
           law.cumulativeAreaFraction(p.rock_max_diameter_m);
  };
  const double field = rockCoverage(site, TerrainClass::kObstacles, 20.0 * 30.0);
  const double flat = rockCoverage(site, TerrainClass::kFlat, 40.0 * 30.0);
  // Rocks are kept out of crater bowls, off the cliff and away from the pipe,
  // so a little less than predicted is expected; much less or more is a bug.
  CHECK(field > 0.75 * predicted(p.field_rock_k));
  CHECK(field < 1.1 * predicted(p.field_rock_k));
  CHECK(flat > 0.6 * predicted(p.flat_rock_k));
  CHECK(flat < 1.1 * predicted(p.flat_rock_k));
  CHECK(field > 5 * flat);
  for (const auto& r : site.rocks()) {
    REQUIRE(r.semi_major_m * 2 >= p.rock_min_diameter_m - 1e-9);
    REQUIRE(r.semi_major_m * 2 <= p.rock_max_diameter_m + 1e-9);
    REQUIRE(r.semi_minor_m <= r.semi_major_m);
    REQUIRE(site.contains(r.x_m, r.y_m));
  }
}

TEST_CASE("a rock stands on the heightfield and is flagged as rock") {
  const Site& site = defaultSite();
  const auto& rocks = site.rocks();
  // The biggest rock in the field, so no neighbour or cell rounding hides it.
  const auto big = *std::max_element(rocks.begin(), rocks.end(), [](const auto& a, const auto& b) {
    return a.semi_major_m < b.semi_major_m;
  });
  REQUIRE(big.semi_major_m > 0.3);
  CHECK(site.isRockAt(big.x_m, big.y_m));
  CHECK(site.heightAt(big.x_m, big.y_m) == Approx(big.base_z_m + big.height_m).margin(0.02));
  CHECK(site.heightAt(big.x_m, big.y_m) > site.smoothGroundAt(big.x_m, big.y_m) + 0.2);
}

TEST_CASE("the same site parameters build the same terrain and another seed builds another") {
  SiteParams params;
  params.cell_m = 0.1;  // a coarse site builds fast; the code path is the same
  const Site a = Site::build(params).value();
  const Site b = Site::build(params).value();
  params.seed = 2;
  const Site c = Site::build(params).value();
  REQUIRE(a.rocks().size() == b.rocks().size());
  int same_as_other_seed = 0, samples = 0;
  for (double y = 0.05; y < 30; y += 0.73) {
    for (double x = 0.05; x < 60; x += 0.91) {
      REQUIRE(a.heightAt(x, y) == b.heightAt(x, y));
      same_as_other_seed += a.heightAt(x, y) == c.heightAt(x, y);
      ++samples;
    }
  }
  for (std::size_t i = 0; i < a.rocks().size(); ++i) {
    REQUIRE(a.rocks()[i].x_m == b.rocks()[i].x_m);
    REQUIRE(a.rocks()[i].height_m == b.rocks()[i].height_m);
  }
  CHECK(same_as_other_seed < samples / 100);
  CHECK(a.rocks().size() != c.rocks().size());
}

TEST_CASE("zoneAt labels the flat ground, the hill, the rock field and the pipe") {
  const Site& site = defaultSite();
  CHECK(site.zoneAt(5, 5) == TerrainClass::kFlat);
  CHECK(site.zoneAt(15, 10) == TerrainClass::kFlat);
  CHECK(site.zoneAt(32, 15) == TerrainClass::kHill);
  CHECK(site.zoneAt(25, 15) == TerrainClass::kHill);
  CHECK(site.zoneAt(38, 3) == TerrainClass::kFlat);
  CHECK(site.zoneAt(41, 3) == TerrainClass::kObstacles);
  CHECK(site.zoneAt(55, 25) == TerrainClass::kObstacles);
  CHECK(site.zoneAt(9, 24) == TerrainClass::kObstacles);  // on the pipe
}

TEST_CASE("the hill rises gently on its west side and falls by a cliff on its east side") {
  const Site& site = defaultSite();
  const double y = 15.0, step = 0.05;
  double crest = 0, crest_x = 0;
  for (double x = 15; x < 40; x += step) {
    if (site.hillHeightAt(x, y) > crest) {
      crest = site.hillHeightAt(x, y);
      crest_x = x;
    }
  }
  double west = 0, east = 0;
  for (double x = 15; x < 40; x += step) {
    const double slope = std::abs(site.hillHeightAt(x + step, y) - site.hillHeightAt(x, y)) / step;
    double& side = x + step <= crest_x ? west : east;
    side = std::max(side, slope);
  }
  CHECK(crest > 2.0);
  CHECK(crest < 3.0);
  CHECK(std::atan(west) * 180 / std::numbers::pi < 20.0);
  CHECK(std::atan(east) * 180 / std::numbers::pi > 55.0);
  CHECK(site.zoneAt(crest_x, y) == TerrainClass::kHill);
  CHECK(site.hillHeightAt(10, 15) == 0.0);
}

TEST_CASE(
    "the drain pipe is a true overhang: a ray along its axis enters the opening and stops at the "
    "closed end") {
  const Site& site = defaultSite();
  const ta::sim::Pipe& pipe = site.pipe();
  CHECK(pipe.opening_center_w.x() == Approx(9.0));
  CHECK(pipe.opening_center_w.y() == Approx(21.5));
  const Eigen::Vector3d origin(9.0, 18.0, pipe.opening_center_w.z());
  REQUIRE(origin.z() > site.heightAt(origin.x(), origin.y()) + 0.3);
  const auto hit = site.castRay(origin, Eigen::Vector3d::UnitY(), 50.0);
  REQUIRE(hit);
  CHECK(hit->kind == ta::sim::SurfaceKind::kPipe);
  CHECK(hit->range_m == Approx(21.5 + pipe.length_m - pipe.wall_m - 18.0).margin(1e-6));
  // Inside, the floor lies more than a pipe diameter below the 2.5D surface.
  const double x = 9.0, y = 21.5 + 0.5 * pipe.length_m;
  CHECK(site.surfaceTopAt(x, y) == Approx(*pipe.topZ(x, y)));
  CHECK(site.surfaceTopAt(x, y) - site.heightAt(x, y) > 2 * pipe.inner_radius_m);
  const auto down = site.castRay(Eigen::Vector3d(x, y, 5.0), -Eigen::Vector3d::UnitZ(), 50.0);
  REQUIRE(down);
  CHECK(down->kind == ta::sim::SurfaceKind::kPipe);
  CHECK(down->point_w.z() == Approx(*pipe.topZ(x, y)).margin(1e-9));
  CHECK(site.surfaceTopAt(5, 5) == site.heightAt(5, 5));
}

TEST_CASE("a ray that leaves the site or stays in the sky gets no return") {
  const Site& site = defaultSite();
  CHECK_FALSE(site.castRay(Eigen::Vector3d(5, 5, 1), Eigen::Vector3d(0, 0, 1), 50.0));
  CHECK_FALSE(site.castRay(Eigen::Vector3d(5, 5, 1), Eigen::Vector3d(-1, 0, 0), 50.0));
  const Eigen::Vector3d grazing = Eigen::Vector3d(1, 0, -0.02).normalized();
  const auto far = site.castRay(Eigen::Vector3d(5, 5, 1), grazing, 50.0);
  REQUIRE(far);
  CHECK_FALSE(site.castRay(Eigen::Vector3d(5, 5, 1), grazing, far->range_m - 0.01));
}

TEST_CASE("site parameter validation rejects bad values with the field named") {
  struct Case {
    SiteParams params;
    const char* where;
  };
  auto with = [](auto change) {
    SiteParams p;
    change(p);
    return p;
  };
  const std::vector<Case> cases = {
      {with([](SiteParams& p) { p.cell_m = 0.001; }), "site.cell_m"},
      {with([](SiteParams& p) { p.cell_m = 0.07; }), "site.cell_m"},  // does not tile 60 m
      {with([](SiteParams& p) { p.cell_m = std::nan(""); }), "site.cell_m"},
      {with([](SiteParams& p) { p.roughness_m = -0.01; }), "site.roughness_m"},
      {with([](SiteParams& p) { p.undulation_m = 2; }), "site.undulation_m"},
      {with([](SiteParams& p) { p.hill_height_m = INFINITY; }), "site.hill_height_m"},
      {with([](SiteParams& p) { p.cliff_width_m = 0; }), "site.cliff_width_m"},
      {with([](SiteParams& p) { p.flat_rock_k = 0; }), "site.flat_rock_k"},
      {with([](SiteParams& p) { p.field_rock_k = 0.5; }), "site.field_rock_k"},
      {with([](SiteParams& p) { p.rock_min_diameter_m = 0.001; }), "site.rock_min_diameter_m"},
      {with([](SiteParams& p) { p.rock_max_diameter_m = 0.05; }), "site.rock_max_diameter_m"},
      {with([](SiteParams& p) { p.pipe_outer_radius_m = 3; }), "site.pipe_outer_radius_m"},
      {with([](SiteParams& p) { p.pipe_wall_m = 0.5; }), "site.pipe_wall_m"},
      {with([](SiteParams& p) { p.pipe_length_m = 0.5; }), "site.pipe_length_m"},
      {with([](SiteParams& p) { p.pipe_sink_m = -0.1; }), "site.pipe_sink_m"},
  };
  for (const Case& c : cases) {
    INFO(c.where);
    const auto status = ta::sim::validateSiteParams(c.params);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code == ta::ErrorCode::kInvalid);
    CHECK(status.error().where == c.where);
    const auto built = Site::build(c.params);
    REQUIRE_FALSE(built.ok());
    CHECK(built.error().where == c.where);
  }
  CHECK(ta::sim::validateSiteParams(SiteParams{}).ok());
}

TEST_CASE("the DEM is an ESRI ASCII grid of 60 x 30 one-metre cells, north row first") {
  const Site& site = defaultSite();
  const auto files = ta::sim::formatDem(site, 1.0);
  REQUIRE(files.ok());
  const auto dem = lines(files->dem_asc);
  const auto classes = lines(files->classes_asc);
  REQUIRE(dem.size() == 6 + 30);
  REQUIRE(classes.size() == 6 + 30);
  CHECK(dem[0] == "ncols 60");
  CHECK(dem[1] == "nrows 30");
  CHECK(dem[2] == "xllcorner 0");
  CHECK(dem[3] == "yllcorner 0");
  CHECK(dem[4] == "cellsize 1");
  CHECK(dem[5] == "NODATA_value -9999");
  for (int row = 0; row < 30; ++row) {
    REQUIRE(numbers(dem[6 + row]).size() == 60);
    REQUIRE(numbers(classes[6 + row]).size() == 60);
  }
  // Row r holds cells y in [29 - r, 30 - r]: the pipe (y 21.5..27.5, x ~9) is
  // near the top of the file, the hill in the middle, the rock field at the right.
  auto cls = [&](int col, int cell_y) { return numbers(classes[6 + (29 - cell_y)])[col]; };
  CHECK(cls(9, 24) == 2);
  CHECK(cls(9, 5) == 0);
  CHECK(cls(31, 15) == 1);
  CHECK(cls(50, 2) == 2);
  CHECK(cls(2, 2) == 0);
  CHECK(files->classes_json.find("\"obstacles\"") != std::string::npos);
}

TEST_CASE("DEM values are the surface height of their cells") {
  const Site& site = defaultSite();
  const auto files = ta::sim::formatDem(site, 1.0);
  REQUIRE(files.ok());
  const auto dem = lines(files->dem_asc);
  int near_centre = 0, cells = 0;
  for (int row = 0; row < 30; ++row) {
    const auto values = numbers(dem[6 + row]);
    for (int col = 0; col < 60; ++col) {
      const double x = col + 0.5, y = 29 - row + 0.5;
      // An independent 10 x 10 mean of the 2.5D surface over the cell.
      double mean = 0;
      for (int b = 0; b < 10; ++b) {
        for (int a = 0; a < 10; ++a)
          mean += site.surfaceTopAt(col + (a + 0.5) / 10, 29 - row + (b + 0.5) / 10);
      }
      mean /= 100;
      INFO("cell x " << col << " y " << 29 - row);
      REQUIRE(values[col] == Approx(mean).margin(0.06));
      near_centre += std::abs(values[col] - site.surfaceTopAt(x, y)) < 0.05;
      ++cells;
    }
  }
  // Smooth ground almost everywhere: the cell mean is the centre height.
  CHECK(near_centre > 0.85 * cells);
}

TEST_CASE("the DEM rejects a bad cell size and writes its three files") {
  const Site& site = defaultSite();
  for (const double bad : {0.01, 31.0, std::nan("")}) {
    const auto files = ta::sim::formatDem(site, bad);
    REQUIRE_FALSE(files.ok());
    CHECK(files.error().where == "dem.cell_m");
  }
  const auto half = ta::sim::formatDem(site, 2.5);  // 24 x 12 whole cells
  REQUIRE(half.ok());
  CHECK(lines(half->dem_asc)[0] == "ncols 24");
  CHECK(lines(half->dem_asc)[1] == "nrows 12");
  ta::test::TempDir dir;
  const auto out = dir.path() / "dem";
  REQUIRE(ta::sim::writeDem(site, 1.0, out).ok());
  const auto dem = ta::formats::readFileBytes(out / "dem.asc");
  REQUIRE(dem.ok());
  CHECK(*dem == ta::sim::formatDem(site, 1.0)->dem_asc);
  CHECK(std::filesystem::exists(out / "classes.asc"));
  CHECK(std::filesystem::exists(out / "classes.json"));
}
