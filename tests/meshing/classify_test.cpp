#include "ta/terrain/classify.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/terrain/cell_rule.hpp"
#include "ta/terrain/class_map.hpp"

using namespace ta;

namespace {

// Three Gaussian blobs in 4 dimensions, well apart on the first two.
std::vector<ta::terrain::LabelledSample> blobs(std::size_t per_class, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  const double centres[3][2] = {{0, 0}, {6, 0}, {3, 6}};
  std::vector<ta::terrain::LabelledSample> out;
  for (std::size_t i = 0; i < per_class; ++i) {
    for (int k = 0; k < 3; ++k) {
      ta::terrain::LabelledSample s;
      s.features.resize(4);
      s.features << centres[k][0] + noise(rng), 100 * (centres[k][1] + noise(rng)), noise(rng),
          5 + noise(rng);
      s.label = static_cast<TerrainClass>(k);
      out.push_back(s);
    }
  }
  return out;
}

const std::vector<std::string> kBlobNames = {"a", "b", "c", "d"};

double accuracy(const ta::terrain::Classifier& m,
                const std::vector<ta::terrain::LabelledSample>& samples) {
  std::size_t right = 0;
  for (const auto& s : samples)
    right += ta::terrain::mostProbable(ta::terrain::classProbabilities(m, s.features)) == s.label;
  return static_cast<double>(right) / static_cast<double>(samples.size());
}

// A model whose scan classifier is the fitted blob classifier is not a valid
// terrain model (its features are not the scan features): build real ones here.
ta::terrain::TerrainModel scanOnlyModel(const ta::terrain::Classifier& scan) {
  ta::terrain::TerrainModel m;
  m.scan = scan;
  m.note = "test";
  return m;
}

const sim::Site& site(std::uint64_t seed) {
  static std::map<std::uint64_t, sim::Site> sites;
  auto it = sites.find(seed);
  if (it == sites.end()) {
    sim::SiteParams p;
    p.seed = seed;
    auto built = sim::Site::build(p);
    REQUIRE(built.ok());
    it = sites.emplace(seed, std::move(built).value()).first;
  }
  return it->second;
}

// A small labelled campaign in memory: scan i intends zone i mod 3 (the
// simulator's own pose choice and labels), meshed with the defaults.
std::vector<ta::terrain::LabelledSample> campaignSamples(std::uint64_t site_seed, std::size_t n,
                                                         std::size_t points) {
  const sim::Site& s = site(site_seed);
  sim::CampaignParams params;
  params.lidar.target_points = points;
  std::vector<ta::terrain::LabelledSample> out;
  for (std::size_t i = 0; i < n; ++i) {
    auto pose = sim::chooseCampaignPose(s, params, i, static_cast<TerrainClass>(i % 3));
    REQUIRE(pose.ok());
    sim::ScanRequest request;
    request.rover = *pose;
    request.scan_index = i;
    auto scan = sim::simulateScan(s, request, params.lidar);
    REQUIRE(scan.ok());
    auto meshed = ta::meshing::meshScan(scan->scan, ta::meshing::MeshingParams{});
    REQUIRE(meshed.ok());
    out.push_back(
        {ta::terrain::scanFeatures(meshed->statistics), scan->scan.meta.truth->terrain_class});
  }
  return out;
}

Scan scanAt(double x, double y, double yaw_deg) {
  sim::LidarParams lidar;
  sim::ScanRequest request;
  request.rover = {x, y, yaw_deg};
  auto sim = sim::simulateScan(site(1), request, lidar);
  REQUIRE(sim.ok());
  return std::move(sim->scan);
}

// A square of side 2 m at z = 0 in W as a fan of triangles, the cell
// (0, 0)-(2, 2) covered, tilted about x by tilt_deg.
Mesh square(double tilt_deg, double size_m = 2.0, int n = 8) {
  Mesh m;
  const double t = tilt_deg * 3.14159265358979 / 180;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = size_m * i / n, y = size_m * j / n;
      m.vertices_s.emplace_back(static_cast<float>(x), static_cast<float>(y * std::cos(t)),
                                static_cast<float>(y * std::sin(t)));
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * (n + 1) + i);
      m.triangles.push_back({a, a + 1, a + static_cast<std::uint32_t>(n + 2)});
      m.triangles.push_back(
          {a, a + static_cast<std::uint32_t>(n + 2), a + static_cast<std::uint32_t>(n + 1)});
    }
  }
  return m;
}

}  // namespace

TEST_CASE("training is deterministic for a seed and picks by cross-validation") {
  const auto samples = blobs(40, 7);
  ta::terrain::TrainParams params;
  params.seed = 11;
  auto a = ta::terrain::trainClassifier(samples, kBlobNames, params);
  auto b = ta::terrain::trainClassifier(samples, kBlobNames, params);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a->kind == b->kind);
  CHECK(a->regularization == b->regularization);
  CHECK(a->weights == b->weights);
  CHECK(a->mean == b->mean);
  REQUIRE(a->selection.size() == params.logistic_l2.size() + params.gaussian_shrinkage.size());
  for (std::size_t i = 0; i < a->selection.size(); ++i) {
    CHECK(a->selection[i].cv_accuracy == b->selection[i].cv_accuracy);
    CHECK(a->selection[i].cv_log_loss == b->selection[i].cv_log_loss);
  }
  // The chosen candidate is the best one cross-validated.
  double best = 0;
  for (const auto& c : a->selection) best = std::max(best, c.cv_accuracy);
  bool chosen_is_best = false;
  for (const auto& c : a->selection) {
    chosen_is_best |=
        c.kind == a->kind && c.regularization == a->regularization && c.cv_accuracy == best;
  }
  CHECK(chosen_is_best);
  // Standardisation: feature b is 100 times larger; the mean and scale say so.
  CHECK(a->scale[1] > 50 * a->scale[0]);
  // Separated blobs: nearly every held-out sample right.
  CHECK(accuracy(*a, blobs(50, 8)) > 0.95);
}

TEST_CASE("both model kinds give probabilities that sum to 1 and separate the blobs") {
  const auto train = blobs(40, 1);
  const auto test = blobs(40, 2);
  for (const bool gaussian : {false, true}) {
    INFO((gaussian ? "gaussian" : "logistic"));
    ta::terrain::TrainParams params;
    if (gaussian) {
      params.logistic_l2.clear();
    } else {
      params.gaussian_shrinkage.clear();
    }
    auto m = ta::terrain::trainClassifier(train, kBlobNames, params);
    REQUIRE(m.ok());
    CHECK(m->kind == (gaussian ? ta::terrain::ClassifierKind::kGaussian
                               : ta::terrain::ClassifierKind::kLogistic));
    CHECK(accuracy(*m, test) > 0.95);
    const auto p = ta::terrain::classProbabilities(*m, test[0].features);
    CHECK(p[0] + p[1] + p[2] == Approx(1.0));
    for (double v : p) CHECK((v >= 0 && v <= 1));
    // A non-finite feature is read as the training mean, not propagated.
    Eigen::VectorXd x = test[0].features;
    x[2] = std::nan("");
    const auto q = ta::terrain::classProbabilities(*m, x);
    CHECK(std::isfinite(q[0]));
  }
}

TEST_CASE(
    "training refuses too few samples, a missing class and non-finite features, naming them") {
  auto few = ta::terrain::trainClassifier(blobs(2, 1), kBlobNames, {});
  REQUIRE_FALSE(few.ok());
  CHECK(few.error().where == "train");
  auto samples = blobs(10, 1);
  for (auto& s : samples)
    if (s.label == TerrainClass::kHill) s.label = TerrainClass::kFlat;
  auto missing = ta::terrain::trainClassifier(samples, kBlobNames, {});
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().detail.find("hill") != std::string::npos);
  samples = blobs(10, 1);
  samples[3].features[1] = std::numeric_limits<double>::infinity();
  CHECK_FALSE(ta::terrain::trainClassifier(samples, kBlobNames, {}).ok());
  ta::terrain::TrainParams bad;
  bad.folds = 1;
  CHECK(ta::terrain::trainClassifier(blobs(10, 1), kBlobNames, bad).error().where == "train.folds");
}

TEST_CASE("a model round-trips through its JSON exactly, both kinds, with its cell classifier") {
  const auto& model = ta::terrain::defaultTerrainModel();
  REQUIRE(model.ok());
  REQUIRE(model->has_cells);
  const std::string text = ta::terrain::writeTerrainModel(*model);
  auto back = ta::terrain::parseTerrainModel(text);
  REQUIRE(back.ok());
  CHECK(ta::terrain::writeTerrainModel(*back) == text);
  // Both kinds, fitted on scan-feature-sized data.
  std::vector<ta::terrain::LabelledSample> samples;
  for (const auto& s : blobs(20, 3)) {
    ta::terrain::LabelledSample t;
    t.features =
        Eigen::VectorXd::Zero(static_cast<Eigen::Index>(ta::terrain::scanFeatureNames().size()));
    t.features.head(4) = s.features;
    t.features[5] = s.features[0] * 0.5 + 3;  // not constant, not all zero
    t.label = s.label;
    samples.push_back(t);
  }
  for (const bool gaussian : {false, true}) {
    ta::terrain::TrainParams params;
    if (gaussian) params.logistic_l2.clear();
    if (!gaussian) params.gaussian_shrinkage.clear();
    auto c = ta::terrain::trainClassifier(samples, ta::terrain::scanFeatureNames(), params);
    REQUIRE(c.ok());
    const ta::terrain::TerrainModel m = scanOnlyModel(*c);
    auto parsed = ta::terrain::parseTerrainModel(ta::terrain::writeTerrainModel(m));
    REQUIRE(parsed.ok());
    CHECK_FALSE(parsed->has_cells);
    const auto p = ta::terrain::classProbabilities(m.scan, samples[5].features);
    const auto q = ta::terrain::classProbabilities(parsed->scan, samples[5].features);
    CHECK(p == q);  // bit for bit
  }
}

TEST_CASE("model parsing rejects bad documents, naming the field") {
  CHECK(ta::terrain::parseTerrainModel("not json").error().where == "model");
  CHECK(ta::terrain::parseTerrainModel("[]").error().where == "model");
  CHECK(ta::terrain::parseTerrainModel(R"({"format": "x", "format_version": 1})").error().where ==
        "model.format");
  CHECK(ta::terrain::parseTerrainModel(R"({"format": 5, "format_version": 1})").error().where ==
        "model.format");
  CHECK(ta::terrain::parseTerrainModel(
            R"({"format": "terrain-atlas class model", "format_version": 2})")
            .error()
            .code == ErrorCode::kUnsupported);
  CHECK(ta::terrain::parseTerrainModel(
            R"({"format": "terrain-atlas class model", "format_version": 1})")
            .error()
            .where == "model.scan");
  std::string deep(100, '[');
  CHECK_FALSE(ta::terrain::parseTerrainModel(deep).ok());

  const std::string good = std::string(ta::terrain::defaultTerrainModelJson());
  // Edits inside the scan classifier (keys are written in order: "cells" comes first).
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const auto at = t.find(from, t.find("\"scan\": {"));
    REQUIRE(at != std::string::npos);
    t.replace(at, from.size(), to);
    return ta::terrain::parseTerrainModel(t);
  };
  auto renamed = replaced("\"perimeter_m\"", "\"perimeter_ft\"");
  REQUIRE_FALSE(renamed.ok());
  CHECK(renamed.error().code == ErrorCode::kUnsupported);
  CHECK(renamed.error().where == "model.scan.features");
  auto kind = replaced("\"kind\"", "\"kind_\"");
  REQUIRE_FALSE(kind.ok());
  CHECK(kind.error().where == "model.scan.kind");
  // Bookkeeping of the wrong type is ignored, never thrown.
  auto selection = replaced("\"cv_accuracy\": ", "\"cv_accuracy\": \"high\", \"x\": ");
  CHECK(selection.ok());
  auto scale = replaced("\"scale\": [", "\"scale\": [-1, ");
  REQUIRE_FALSE(scale.ok());
  CHECK(scale.error().where == "model.scan.scale");
}

TEST_CASE("scan features: the paper's seven first, finite for empty statistics") {
  const auto& names = ta::terrain::scanFeatureNames();
  REQUIRE(names.size() >= 7);
  CHECK(names[0] == "perimeter_m");
  CHECK(names[2] == "effective_range_m");
  CHECK(names[6] == "slope_std_deg");
  const Eigen::VectorXd x = ta::terrain::scanFeatures(ta::meshing::ScanStatistics{});
  CHECK(static_cast<std::size_t>(x.size()) == names.size());
  CHECK(x.allFinite());
}

// Floor: 12 held-out scans of 8000 points from another site seed; with a
// model fitted on 24 scans the simulator's zones are far apart in the paper's
// features (the 91-scan figure is in docs/BENCHMARKS.md, "Classification").
TEST_CASE(
    "a model trained on one small simulated campaign labels a held-out one at least 75 % right") {
  const auto train = campaignSamples(1, 24, 8000);
  const auto test = campaignSamples(2, 12, 8000);
  ta::terrain::TrainParams params;
  params.seed = 3;
  params.folds = 4;
  auto m = ta::terrain::trainClassifier(train, ta::terrain::scanFeatureNames(), params);
  REQUIRE(m.ok());
  const double acc = accuracy(*m, test);
  INFO("held-out accuracy " << acc);
  CHECK(acc >= 0.75);
}

TEST_CASE(
    "per-cell labels of pure zones come out right with the default model: mid flat area, the hill "
    "top") {
  const auto model = ta::terrain::defaultTerrainModel();
  REQUIRE(model.ok());
  const ta::terrain::GroundGrid grid =
      ta::terrain::GroundGrid::covering(0, 0, 60, 30, model->cell_grid.cell_m);
  ta::terrain::ClassMapBuilder builder(grid, *model);
  const Scan flat = scanAt(4.0, 6.0, 20.0);
  // The hill top is hard to see (grazing from every side); from the north
  // foot a scan covers the cells within ~2.5 m of the crest (32, 15).
  const Scan hill = scanAt(31.0, 27.0, -90.0);
  for (const Scan* s : {&flat, &hill}) {
    auto meshed = ta::meshing::meshScan(*s, ta::meshing::MeshingParams{});
    REQUIRE(meshed.ok());
    builder.add(meshed->mesh, s->meta.T_WS, s->meta.captured_at_ms, s == &hill ? 2 : 1);
  }
  const ta::terrain::ClassMap map = builder.finish();
  auto classAt = [&](double x, double y) {
    const auto c = static_cast<std::size_t>(std::floor((x - grid.x0_m) / grid.cell_m));
    const auto r = static_cast<std::size_t>(std::floor((y - grid.y0_m) / grid.cell_m));
    return map.classes[r * grid.cols + c];
  };
  CHECK(classAt(13.0, 11.0) == static_cast<std::int8_t>(TerrainClass::kFlat));
  CHECK(classAt(31.0, 17.0) == static_cast<std::int8_t>(TerrainClass::kHill));
  CHECK(map.observed_cells > 20);
  double area = 0;
  for (double a : map.area_m2) area += a;
  CHECK(area == Approx(static_cast<double>(map.observed_cells) * grid.cell_m * grid.cell_m));
}

TEST_CASE(
    "cell measures: a level square covers its cell with zero slope, a tilted one reads its tilt") {
  ta::terrain::CellGridParams params;
  params.neighbourhood_m = 0;
  const ta::terrain::GroundGrid grid = ta::terrain::GroundGrid::covering(0, 0, 2, 2, 2.0);
  REQUIRE(grid.cellCount() == 1);
  const auto level = ta::terrain::measureCells(grid, square(0), Pose::identity(), params);
  REQUIRE(level.size() == 1);
  CHECK(level[0].features[0] == Approx(1.0));               // coverage
  CHECK(level[0].features[1] == Approx(0.0).margin(1e-6));  // slope
  CHECK(level[0].features[4] == Approx(0.0).margin(1e-6));  // roughness
  const auto tilted = ta::terrain::measureCells(
      grid, square(40, 2.0 / std::cos(40 * 3.14159265358979 / 180)), Pose::identity(), params);
  REQUIRE(tilted.size() == 1);
  CHECK(tilted[0].features[1] == Approx(40.0).margin(0.01));
  CHECK(tilted[0].features[3] == Approx(1.0));                // all steep
  CHECK(tilted[0].features[6] == Approx(40.0).margin(0.01));  // plane slope
  // Relief from the surface points inside the cell: the top edge lies on the next cell's border.
  const double rise_m = 2.0 * std::tan(40 * 3.14159265358979 / 180);
  CHECK(tilted[0].features[5] > 0.9 * rise_m);
  CHECK(tilted[0].features[5] <= rise_m);
  // A square covering a quarter of the cell is below min_coverage (0.25 exactly is kept; 0.2 not).
  params.min_coverage = 0.3;
  CHECK(ta::terrain::measureCells(grid, square(0, 1.0), Pose::identity(), params).empty());
}

TEST_CASE(
    "where submaps cover a cell, the finest over its centre wins, then the newest, whatever the "
    "order they are added in") {
  auto model = ta::terrain::defaultTerrainModel();
  REQUIRE(model.ok());
  model->cell_grid.neighbourhood_m = 0;
  const ta::terrain::GroundGrid grid = ta::terrain::GroundGrid::covering(0, 0, 2, 2, 2.0);
  // A 60-degree face in 0.25 m steps and level ground in 1 m steps: the face is finer.
  const Mesh coarse_level = square(0, 2.0, 2);
  const Mesh fine_steep = square(60, 2.0 / std::cos(60 * 3.14159265358979 / 180), 16);
  auto winner = [&](const Mesh& first, std::int64_t t_first, std::int64_t id_first,
                    const Mesh& second, std::int64_t t_second, std::int64_t id_second) {
    ta::terrain::ClassMapBuilder b(grid, *model);
    b.add(first, Pose::identity(), t_first, id_first);
    b.add(second, Pose::identity(), t_second, id_second);
    const ta::terrain::ClassMap m = b.finish();
    REQUIRE(m.observed_cells == 1);
    return std::make_pair(m.classes[0], m.source[0]);
  };
  // The older fine face beats the newer coarse ground, in either order.
  const auto steep_wins = winner(fine_steep, 1000, 1, coarse_level, 2000, 2);
  CHECK(steep_wins.second == 1);
  CHECK(winner(coarse_level, 2000, 2, fine_steep, 1000, 1) == steep_wins);
  CHECK(steep_wins.first != static_cast<std::int8_t>(TerrainClass::kFlat));
  // Equal triangles: the later capture, then the higher id.
  const Mesh level = square(0);
  CHECK(winner(level, 1000, 7, level, 2000, 3).second == 3);
  CHECK(winner(level, 2000, 3, level, 1000, 7).second == 3);
  CHECK(winner(level, 1000, 3, level, 1000, 7).second == 7);
  CHECK(winner(level, 1000, 7, level, 1000, 3).second == 7);
  CHECK(winner(level, 1000, 7, level, 1000, 3).first ==
        static_cast<std::int8_t>(TerrainClass::kFlat));
}

TEST_CASE(
    "the per-cell rule ranks the finer mean edge first, then the later capture, then the id") {
  using ta::terrain::CellClaim;
  using ta::terrain::winsCell;
  const CellClaim nobody;
  const CellClaim fine{0.1, 1000, 1}, coarse_newer{0.5, 2000, 2};
  CHECK(winsCell(fine, nobody));
  CHECK_FALSE(winsCell(nobody, fine));
  CHECK(winsCell(fine, coarse_newer));
  CHECK_FALSE(winsCell(coarse_newer, fine));
  CHECK(winsCell(CellClaim{0.1, 2000, 1}, CellClaim{0.1, 1000, 9}));
  CHECK(winsCell(CellClaim{0.1, 1000, 9}, CellClaim{0.1, 1000, 1}));
  CHECK_FALSE(winsCell(CellClaim{0.1, 1000, 1}, CellClaim{0.1, 1000, 1}));
  // Covering the cell without its centre ranks after every submap over the centre.
  CHECK(winsCell(CellClaim{5.0, 0, 1}, CellClaim{ta::terrain::CellClaim{}.mean_edge_m, 9000, 2}));
  // The mean is over every edge of every triangle over the centre.
  ta::terrain::CentreCover cover;
  CHECK(cover.empty());
  cover.add({0, 0, 0}, {3, 0, 0}, {0, 4, 0});  // edges 3, 5, 4
  cover.add({0, 0, 0}, {1, 0, 0}, {0, 1, 0});  // edges 1, sqrt 2, 1
  CHECK(cover.meanEdgeM() == Approx((12.0 + 2.0 + std::sqrt(2.0)) / 6));
  CHECK(ta::terrain::coversXy({0, 0, 0}, {2, 0, 0}, {0, 2, 0}, 1, 1));  // on the edge
  CHECK_FALSE(ta::terrain::coversXy({0, 0, 0}, {2, 0, 0}, {0, 2, 0}, 1.1, 1));
  CHECK_FALSE(ta::terrain::coversXy({0, 0, 0}, {2, 0, 0}, {2, 0, 5}, 1, 0));  // seen edge-on
}
