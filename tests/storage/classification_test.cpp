#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "storage/damage.hpp"
#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"
#include "ta/terrain/classify.hpp"

using namespace ta;

namespace {

// A hand-made scan model: standardisation off (mean 0, scale 1); hill wins
// when the area-weighted mean slope passes 30 degrees, else flat; obstacles
// never. Shows plainly which statistic decides.
std::string slopeModel() {
  ta::terrain::TerrainModel m;
  const auto& names = ta::terrain::scanFeatureNames();
  const auto f = static_cast<Eigen::Index>(names.size());
  m.scan.kind = ta::terrain::ClassifierKind::kLogistic;
  m.scan.features = names;
  m.scan.mean = Eigen::VectorXd::Zero(f);
  m.scan.scale = Eigen::VectorXd::Ones(f);
  m.scan.weights = Eigen::MatrixXd::Zero(3, f + 1);
  const auto slope = std::find(names.begin(), names.end(), "mean_slope_area_deg") - names.begin();
  m.scan.weights(1, slope) = 1.0;
  m.scan.weights(1, f) = -30.0;
  m.scan.weights(2, f) = -1000.0;
  m.note = "slope > 30 deg is hill";
  // The default model's cell classifier, so class maps still work.
  const auto d = ta::terrain::defaultTerrainModel();
  REQUIRE(d.ok());
  m.cell = d->cell;
  m.cell_grid = d->cell_grid;
  m.has_cells = true;
  return ta::terrain::writeTerrainModel(m);
}

storage::SubmapRecord ingest(storage::Atlas& atlas, const Scan& scan) {
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  storage::IngestParams params;
  params.levels = false;  // not about levels, and many scans
  auto out = storage::processNextScan(atlas, params);
  REQUIRE(out.ok());
  REQUIRE(out->has_value());
  REQUIRE((*out)->submap);
  return *(*out)->submap;
}

}  // namespace

TEST_CASE("a fresh atlas gets the shipped default model as version 1, active, and it parses",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  auto models = atlas->listModels();
  REQUIRE(models.ok());
  REQUIRE(models->size() == 1);
  CHECK(models->at(0).version == 1);
  CHECK(models->at(0).active);
  CHECK(models->at(0).params == std::string(ta::terrain::defaultTerrainModelJson()));
  auto active = atlas->activeTerrainModel();
  REQUIRE(active.ok());
  REQUIRE(active->has_value());
  CHECK((*active)->version == 1);
  CHECK((*active)->model.has_cells);
}

TEST_CASE("a model round-trips through the atlas and a bad one is refused, changing nothing",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  const std::string text = slopeModel();
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    auto stored = (*atlas)->addTerrainModel(text, "test");
    REQUIRE(stored.ok());
    CHECK(stored->version == 2);
    auto bad = (*atlas)->addTerrainModel(
        R"({"format": "terrain-atlas class model", "format_version": 1})", "x");
    REQUIRE_FALSE(bad.ok());
    CHECK(bad.error().where == "model.scan");
  }
  auto atlas = ta::test::openAtlas(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->listModels()->size() == 2);
  auto active = (*atlas)->activeTerrainModel();
  REQUIRE(active.ok());
  REQUIRE(active->has_value());
  CHECK((*active)->version == 2);
  CHECK(ta::terrain::writeTerrainModel((*active)->model) == text);
}

TEST_CASE("ingest classifies each new submap with the active model", "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto s = ingest(*atlas, test::simScan(1, 4.0, 8.0, 20.0));
  REQUIRE(s.classification);
  CHECK(s.classification->model_version == 1);
  const auto& p = s.classification->probability;
  CHECK(p[0] + p[1] + p[2] == Approx(1.0));
  CHECK(s.classification->terrain_class == ta::terrain::mostProbable(p));
  // Flat ground with few rocks, seen from the flat zone.
  CHECK(s.classification->terrain_class == TerrainClass::kFlat);
}

TEST_CASE("relabelling applies a new model to every submap and leaves unchanged ones alone",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto a = ingest(*atlas, test::simScan(1, 4.0, 8.0, 20.0));
  const auto b = ingest(*atlas, test::simScan(2, 6.0, 20.0, -10.0));
  REQUIRE(atlas->addTerrainModel(slopeModel(), "slope").ok());
  auto report = atlas->relabelSubmaps();
  REQUIRE(report.ok());
  CHECK(report->model_version == 2);
  CHECK(report->submaps == 2);
  CHECK(report->changed == 2);
  for (const auto& before : {a, b}) {
    const auto after = atlas->submap(before.id);
    REQUIRE(after.ok());
    REQUIRE(after->classification);
    CHECK(after->classification->model_version == 2);
    CHECK(after->version == before.version + 1);
    // Gentle ground: under 30 degrees on average.
    CHECK(after->classification->terrain_class == TerrainClass::kFlat);
  }
  auto again = atlas->relabelSubmaps();
  REQUIRE(again.ok());
  CHECK(again->changed == 0);
  CHECK(atlas->submap(a.id)->version == a.version + 1);
}

TEST_CASE("classification after re-localization uses the new pose", "[backends]") {
  auto atlas = test::memoryAtlas();
  REQUIRE(atlas->addTerrainModel(slopeModel(), "slope").ok());
  const auto s = ingest(*atlas, test::simScan(1, 4.0, 8.0, 20.0));
  REQUIRE(s.classification);
  CHECK(s.classification->terrain_class == TerrainClass::kFlat);
  CHECK(s.statistics.mean_slope_area_deg < 30);
  // Rolled 70 degrees about the site's x axis: the same ground now stands as a steep face.
  Pose rolled = s.T_WS;
  rolled.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(70 * 3.14159265358979 / 180, Eigen::Vector3d::UnitX())) *
      s.T_WS.rotation;
  auto moved = atlas->updateSubmapPose(s.id, rolled);
  REQUIRE(moved.ok());
  CHECK(moved->statistics.mean_slope_area_deg > 30);
  REQUIRE(moved->classification);
  CHECK(moved->classification->terrain_class == TerrainClass::kHill);
  CHECK(moved->classification->model_version == 2);
  // And back: flat again, also through relabelSubmaps, which reads the current statistics.
  auto back = atlas->updateSubmapPose(s.id, s.T_WS);
  REQUIRE(back.ok());
  CHECK(back->classification->terrain_class == TerrainClass::kFlat);
  REQUIRE(atlas->relabelSubmaps().ok());
  CHECK(atlas->submap(s.id)->classification->terrain_class == TerrainClass::kFlat);
}

TEST_CASE("the class map of a region labels the pure zones and sums the areas per class",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  ingest(*atlas, test::simScan(1, 4.0, 6.0, 20.0, 31000));
  ingest(*atlas,
         test::simScan(2, 31.0, 27.0, -90.0, 31000));  // the hill top seen from its north foot
  storage::ClassMapQuery q;
  q.region.box = storage::Box3::of2d(0, 0, 60, 30);
  auto answer = atlas->classMap(q);
  REQUIRE(answer.ok());
  CHECK(answer->model_version == 1);
  CHECK(answer->submaps == 2);
  const ta::terrain::ClassMap& map = answer->map;
  CHECK(map.grid.cell_m == 2.0);
  CHECK(map.grid.cols == 30);
  CHECK(map.grid.rows == 15);
  auto classAt = [&](double x, double y) {
    const auto c = static_cast<std::size_t>(std::floor((x - map.grid.x0_m) / map.grid.cell_m));
    const auto r = static_cast<std::size_t>(std::floor((y - map.grid.y0_m) / map.grid.cell_m));
    return map.classes[r * map.grid.cols + c];
  };
  CHECK(classAt(13.0, 11.0) == static_cast<std::int8_t>(TerrainClass::kFlat));
  CHECK(classAt(31.0, 17.0) == static_cast<std::int8_t>(TerrainClass::kHill));
  double area = 0;
  for (double a : map.area_m2) area += a;
  CHECK(area == Approx(4.0 * static_cast<double>(map.observed_cells)));

  // A sub-box gives the same labels in its cells (measures do not depend on the box).
  storage::ClassMapQuery sub;
  sub.region.box = storage::Box3::of2d(26, 12, 36, 22);
  auto part = atlas->classMap(sub);
  REQUIRE(part.ok());
  CHECK(part->map.grid.x0_m == 26.0);
  for (std::size_t r = 0; r < part->map.grid.rows; ++r) {
    for (std::size_t c = 0; c < part->map.grid.cols; ++c) {
      const double x = part->map.grid.x0_m + (static_cast<double>(c) + 0.5) * 2;
      const double y = part->map.grid.y0_m + (static_cast<double>(r) + 0.5) * 2;
      CHECK(part->map.classes[r * part->map.grid.cols + c] == classAt(x, y));
    }
  }

  // After a pose update the map follows the submap: moved 100 m east, it leaves the site's box.
  Pose far = atlas->submap(SubmapId{2})->T_WS;
  far.translation_m.x() += 100;
  REQUIRE(atlas->updateSubmapPose(SubmapId{2}, far).ok());
  auto after = atlas->classMap(q);
  REQUIRE(after.ok());
  CHECK(after->submaps == 1);
  const auto c = static_cast<std::size_t>(31.0 / 2), r = static_cast<std::size_t>(17.0 / 2);
  CHECK(after->map.classes[r * after->map.grid.cols + c] == ta::terrain::kUnobservedCell);
}

TEST_CASE("class map queries check their box, cell size and size, naming the field", "[backends]") {
  auto atlas = test::memoryAtlas();
  storage::ClassMapQuery q;
  CHECK(atlas->classMap(q).error().where == "bbox");
  q.region.box = storage::Box3::of2d(0, 0, 10, 10);
  q.cell_m = 0.01;
  CHECK(atlas->classMap(q).error().where == "cell_m");
  q.cell_m = 2.0;
  q.region.box = storage::Box3::of2d(0, 0, 1e6, 1e6);
  CHECK(atlas->classMap(q).error().where == "bbox");
  q.region.box = storage::Box3::of2d(5, 0, 1, 1);
  CHECK(atlas->classMap(q).error().where == "bbox");
  q.region.box = storage::Box3::of2d(0, 0, 10, 10);
  auto empty = atlas->classMap(q);
  REQUIRE(empty.ok());
  CHECK(empty->map.observed_cells == 0);
  CHECK(empty->map.grid.cellCount() == 25);
}

TEST_CASE(
    "an atlas on an older shipped default model gets today's as its next version and re-labels",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "atlas.db").string();
  SubmapId id;
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    id = ingest(**atlas, test::simScan(1, 22.0, 15.0, 0.0, 3000)).id;
  }
  // As an atlas of the first revision left it: its label from that model.
  test::tamper(path,
               "DELETE FROM atlas_info WHERE key = 'default_model_revision'; "
               "UPDATE submaps SET class = 'obstacles', p_flat = 0, p_hill = 0, p_obstacles = 1");
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    auto models = (*atlas)->listModels();
    REQUIRE(models.ok());
    REQUIRE(models->size() == 2);
    CHECK_FALSE(models->at(0).active);
    CHECK(models->at(1).active);
    CHECK(models->at(1).params == std::string(ta::terrain::defaultTerrainModelJson()));
    CHECK_THAT(models->at(1).note, Catch::Contains("revision 2"));
    auto s = (*atlas)->submap(id);
    REQUIRE(s.ok());
    REQUIRE(s->classification);
    CHECK(s->classification->model_version == 2);
    CHECK(s->classification->probability[2] < 1.0);
  }
  // Once: reopened, nothing more.
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    CHECK((*atlas)->listModels()->size() == 2);
  }
  // A model the operator trained is theirs to retrain: it stays active.
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->addTerrainModel(slopeModel(), "trained here").ok());
  }
  test::tamper(path, "DELETE FROM atlas_info WHERE key = 'default_model_revision'");
  auto atlas = ta::test::openAtlas(path);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->listModels()->size() == 3);
  CHECK((*atlas)->activeModel()->value().note == "trained here");
}
