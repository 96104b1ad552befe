// Terrain classification from the command line (DESIGN.md "Classification"):
//   atlas train --campaign DIR... [--db ATLAS] [--out MODEL.json] [--seed N]
//       meshes labelled simulator campaigns (each scan's sidecar carries its
//       class; classes.asc, from `atlas simulate --dem`, the class of each
//       ground cell), fits the per-scan and per-cell classifiers
//       (ta/terrain/classify.hpp), writes the model and/or stores it in the
//       atlas as the new active version and re-labels every submap;
//   atlas classify --db ATLAS
//       re-labels every submap with the active model from its current
//       statistics (a re-localized submap with its new pose);
//   atlas eval (--db ATLAS | --model MODEL.json) --campaign DIR...
//       scores a model on campaigns it never saw: per-scan accuracy,
//       per-class precision and recall, the confusion matrix, and the same
//       per ground cell against classes.asc.
// Meshing uses the pipeline's defaults (as `atlas ingest` does), on
// --threads workers, with a progress bar on stderr.

#include "ta/terrain/classify.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "progress.hpp"
#include "scan_files.hpp"
#include "ta/cli/options.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/terrain/class_map.hpp"

namespace ta::tools {
namespace {

constexpr int K = kTerrainClassCount;

// ---- Campaigns, meshed -----------------------------------------------------------

struct MeshedLabelledScan {
  std::string file;
  ScanMeta meta;
  TerrainClass label = TerrainClass::kFlat;
  meshing::ScanStatistics statistics;
  Mesh mesh;  // final mesh, S
};

struct MeshedCampaign {
  std::filesystem::path dir;
  std::vector<MeshedLabelledScan> scans;
  std::optional<DemGrid> truth;  // classes.asc: 0 flat, 1 hill, 2 obstacles
};

Result<std::string> readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error::io(path.string(), "cannot open");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) return Error::io(path.string(), "read failed");
  return text.str();
}

// Every scan of every campaign through the meshing pipeline. A scan without
// a truth label is an error: these commands need labelled data.
Result<std::vector<MeshedCampaign>> meshCampaigns(const std::vector<std::filesystem::path>& dirs,
                                                  const meshing::MeshingParams& params,
                                                  unsigned threads, bool need_truth_grid) {
  std::vector<MeshedCampaign> campaigns;
  std::vector<std::pair<std::size_t, std::filesystem::path>> jobs;
  for (const auto& dir : dirs) {
    if (!std::filesystem::is_directory(dir))
      return Error::notFound(dir.string(), "not a campaign folder");
    TA_ASSIGN_OR_RETURN(auto files, collectScanFiles({dir}));
    MeshedCampaign c;
    c.dir = dir;
    const auto classes = dir / "classes.asc";
    if (std::filesystem::exists(classes)) {
      TA_ASSIGN_OR_RETURN(const std::string text, readFile(classes));
      auto grid = formats::parseEsriAscii(text);
      if (!grid.ok()) return Error::invalid(classes.string(), grid.error().message());
      c.truth = std::move(grid).value();
    } else if (need_truth_grid) {
      return Error::notFound(classes.string(),
                             "required: the per-cell truth (atlas simulate --dem)");
    }
    c.scans.resize(files.size());
    for (const auto& f : files) jobs.emplace_back(campaigns.size(), f);
    campaigns.push_back(std::move(c));
  }
  std::vector<std::size_t> slot(jobs.size());
  {
    std::vector<std::size_t> next(campaigns.size(), 0);
    for (std::size_t i = 0; i < jobs.size(); ++i) slot[i] = next[jobs[i].first]++;
  }
  Progress progress("scans meshed", jobs.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex mu;
  std::optional<Error> failure;
  auto worker = [&] {
    while (true) {
      const std::size_t i = next++;
      if (i >= jobs.size()) return;
      {
        std::lock_guard lock(mu);
        if (failure) return;
      }
      const auto& [ci, file] = jobs[i];
      auto fail = [&](Error e) {
        std::lock_guard lock(mu);
        if (!failure) failure = std::move(e);
      };
      auto scan = loadScanFiles(file, sidecarPathFor(file));
      if (!scan.ok()) {
        fail(scan.error());
        return;
      }
      if (!scan->meta.truth) {
        fail(Error::invalid(sidecarPathFor(file).string() + ": truth",
                            "required: a labelled scan (simulator)"));
        return;
      }
      auto meshed = meshing::meshScan(*scan, params);
      if (!meshed.ok()) {
        fail(Error::invalid(file.string(), meshed.error().message()));
        return;
      }
      MeshedLabelledScan& out = campaigns[ci].scans[slot[i]];
      out.file = file.string();
      out.meta = scan->meta;
      out.label = scan->meta.truth->terrain_class;
      out.statistics = meshed->statistics;
      out.mesh = std::move(meshed->mesh);
      progress.update(++done);
    }
  };
  const unsigned n = std::max(1u, threads ? threads : std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < n; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (failure) return *failure;
  return campaigns;
}

// The truth class of a ground cell: the most common class among the truth
// grid's cells whose centres fall inside it, or its centre's truth cell when
// the truth grid is coarser; nothing outside the truth grid or on nodata.
std::optional<TerrainClass> truthOfCell(const DemGrid& truth, double x0_m, double y0_m,
                                        double cell_m) {
  std::array<int, K> votes{};
  auto vote = [&](double x, double y) {
    const double c = std::floor((x - truth.x0_m) / truth.cell_m),
                 r = std::floor((y - truth.y0_m) / truth.cell_m);
    if (c < 0 || r < 0 || c >= static_cast<double>(truth.ncols) ||
        r >= static_cast<double>(truth.nrows))
      return;
    const float v = truth.at(static_cast<std::size_t>(c), static_cast<std::size_t>(r));
    if (std::isnan(v)) return;
    const int k = static_cast<int>(std::lround(v));
    if (k >= 0 && k < K) ++votes[static_cast<std::size_t>(k)];
  };
  const int steps = std::max(1, static_cast<int>(std::round(cell_m / truth.cell_m)));
  for (int i = 0; i < steps; ++i)
    for (int j = 0; j < steps; ++j)
      vote(x0_m + (i + 0.5) * cell_m / steps, y0_m + (j + 0.5) * cell_m / steps);
  const auto best = std::max_element(votes.begin(), votes.end());
  if (*best == 0) return std::nullopt;
  return static_cast<TerrainClass>(best - votes.begin());
}

terrain::GroundGrid gridOver(const Mesh& mesh_s, const Pose& T_WS, double cell_m) {
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (const auto& v : mesh_s.vertices_s) {
    const Eigen::Vector2d p = T_WS.apply(v.cast<double>()).head<2>();
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return terrain::GroundGrid::covering(lo.x(), lo.y(), hi.x(), hi.y(), cell_m);
}

// ---- Scores ------------------------------------------------------------------------

struct Confusion {
  std::array<std::array<std::size_t, K>, K> n{};  // [truth][predicted]

  void add(TerrainClass truth, TerrainClass predicted) {
    ++n[static_cast<std::size_t>(truth)][static_cast<std::size_t>(predicted)];
  }
  std::size_t total() const {
    std::size_t t = 0;
    for (const auto& r : n)
      for (std::size_t v : r) t += v;
    return t;
  }
  double accuracy() const {
    std::size_t right = 0;
    for (int k = 0; k < K; ++k) right += n[k][k];
    return total() ? static_cast<double>(right) / static_cast<double>(total()) : 0.0;
  }
  void print(const char* what) const {
    std::printf("%s: accuracy %.1f %% (%zu of %zu)\n", what, 100.0 * accuracy(),
                static_cast<std::size_t>(std::lround(accuracy() * static_cast<double>(total()))),
                total());
    std::printf("  %-10s %9s %9s %9s   %9s %9s\n", "truth \\ predicted", "flat", "hill",
                "obstacles", "precision", "recall");
    for (int k = 0; k < K; ++k) {
      std::size_t row = 0, col = 0;
      for (int j = 0; j < K; ++j) {
        row += n[k][j];
        col += n[j][k];
      }
      const double precision = col ? static_cast<double>(n[k][k]) / static_cast<double>(col) : 0.0;
      const double recall = row ? static_cast<double>(n[k][k]) / static_cast<double>(row) : 0.0;
      std::printf("  %-17s %9zu %9zu %9zu   %8.1f%% %8.1f%%\n",
                  terrainClassName(static_cast<TerrainClass>(k)), n[k][0], n[k][1], n[k][2],
                  100.0 * precision, 100.0 * recall);
    }
  }
};

// ---- train ---------------------------------------------------------------------------

struct TrainOptions {
  std::vector<std::filesystem::path> campaigns;
  std::string db;
  std::string out;
  std::uint64_t seed = 1;
  unsigned threads = 0;
  terrain::CellGridParams cells;
  meshing::MeshingParams meshing;
};

struct TrainCommand {
  TrainOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
};

void printSelection(const char* what, const terrain::Classifier& m) {
  std::printf(
      "%s classifier: %s (regularization %g), %zu flat / %zu hill / %zu obstacles samples\n", what,
      terrain::classifierKindName(m.kind), m.regularization, m.training_counts[0],
      m.training_counts[1], m.training_counts[2]);
  for (const auto& c : m.selection) {
    std::printf("  %-8s %-9g cross-validated accuracy %5.1f %%, log loss %.3f\n",
                terrain::classifierKindName(c.kind), c.regularization, 100.0 * c.cv_accuracy,
                c.cv_log_loss);
  }
}

Status writeFileAtomically(const std::filesystem::path& path, const std::string& text) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return Error::io(path.string(), "cannot write");
    out << text;
    if (!out.flush()) return Error::io(path.string(), "write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return Error::io(path.string(), ec.message());
  return {};
}

int runTrain(const TrainOptions& o, const FlagTable& flags) {
  if (auto st = meshing::validateMeshingParams(o.meshing); !st.ok())
    return reportError(onFlag(flags, st.error()));
  if (auto st = terrain::validateCellGridParams(o.cells, "cells"); !st.ok())
    return reportError(onFlag(flags, st.error()));
  // Open the atlas first: a bad --db fails before minutes of meshing.
  std::unique_ptr<storage::Atlas> atlas;
  if (!o.db.empty()) {
    auto opened = storage::Atlas::open(o.db);
    if (!opened.ok()) return reportError(opened.error());
    atlas = std::move(opened).value();
  }
  auto campaigns = meshCampaigns(o.campaigns, o.meshing, o.threads, true);
  if (!campaigns.ok()) return reportError(campaigns.error());

  std::vector<terrain::LabelledSample> scan_samples, cell_samples;
  for (const MeshedCampaign& c : *campaigns) {
    for (const MeshedLabelledScan& s : c.scans) {
      scan_samples.push_back({terrain::scanFeatures(s.statistics), s.label});
      const terrain::GroundGrid grid = gridOver(s.mesh, s.meta.T_WS, o.cells.cell_m);
      for (const terrain::CellObservation& obs :
           terrain::measureCells(grid, s.mesh, s.meta.T_WS, o.cells)) {
        const double x0 = grid.x0_m + static_cast<double>(obs.index % grid.cols) * grid.cell_m;
        const double y0 = grid.y0_m + static_cast<double>(obs.index / grid.cols) * grid.cell_m;
        const auto truth = truthOfCell(*c.truth, x0, y0, grid.cell_m);
        if (!truth) continue;
        cell_samples.push_back(
            {Eigen::Map<const Eigen::VectorXd>(obs.features.data(), terrain::kCellFeatureCount),
             *truth});
      }
    }
  }
  terrain::TrainParams params;
  params.seed = o.seed;
  auto scan_model = terrain::trainClassifier(scan_samples, terrain::scanFeatureNames(), params);
  if (!scan_model.ok()) return reportError(scan_model.error());
  auto cell_model = terrain::trainClassifier(cell_samples, terrain::cellFeatureNames(), params);
  if (!cell_model.ok()) return reportError(cell_model.error());
  terrain::TerrainModel model;
  model.scan = std::move(scan_model).value();
  model.cell = std::move(cell_model).value();
  model.has_cells = true;
  model.cell_grid = o.cells;
  std::string note = "atlas train --seed " + std::to_string(o.seed) + " on";
  for (const auto& c : *campaigns)
    note += " " + c.dir.filename().string() + " (" + std::to_string(c.scans.size()) + " scans)";
  model.note = note;
  printSelection("scan", model.scan);
  printSelection("cell", model.cell);
  const std::string text = terrain::writeTerrainModel(model);
  if (!o.out.empty()) {
    if (auto st = writeFileAtomically(o.out, text); !st.ok()) return reportError(st.error());
    std::printf("wrote %s\n", o.out.c_str());
  }
  if (atlas) {
    auto stored = atlas->addTerrainModel(text, note);
    if (!stored.ok()) return reportError(stored.error());
    std::printf("stored model version %d in %s (active)\n", stored->version, o.db.c_str());
    Progress progress("submaps re-labelled", 0);
    auto relabelled = atlas->relabelSubmaps([&](std::size_t done, std::size_t total) {
      progress.setTotal(total);
      progress.update(done);
    });
    if (!relabelled.ok()) return reportError(relabelled.error());
    std::printf("re-labelled %zu submaps (%zu changed)\n", relabelled->submaps,
                relabelled->changed);
  }
  return 0;
}

Status finishTrainUsage(const TrainCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("train", "unexpected argument '" + cmd.app->remaining().front() +
                                       "' (see atlas train --help)");
  }
  if (cmd.options.campaigns.empty())
    return Error::invalid("--campaign", "required: at least one labelled campaign");
  if (cmd.options.db.empty() && cmd.options.out.empty()) {
    return Error::invalid("train", "required: --out MODEL.json, --db ATLAS, or both");
  }
  if (cmd.options.threads > 256) return Error::invalid("--threads", "at most 256");
  return {};
}

// ---- classify ------------------------------------------------------------------------

int runClassify(const std::string& db) {
  auto opened = storage::Atlas::open(db);
  if (!opened.ok()) return reportError(opened.error());
  Progress progress("submaps", 0);
  auto report = (*opened)->relabelSubmaps([&](std::size_t done, std::size_t total) {
    progress.setTotal(total);
    progress.update(done);
  });
  if (!report.ok()) return reportError(report.error());
  std::printf(
      "re-labelled %zu submaps with model version %d: %zu changed; %zu flat, %zu hill, %zu "
      "obstacles\n",
      report->submaps, report->model_version, report->changed, report->class_counts[0],
      report->class_counts[1], report->class_counts[2]);
  return 0;
}

// ---- eval ------------------------------------------------------------------------------

struct EvalOptions {
  std::string db;
  std::string model;
  std::vector<std::filesystem::path> campaigns;
  unsigned threads = 0;
  meshing::MeshingParams meshing;
};

struct EvalCommand {
  EvalOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
};

int runEval(const EvalOptions& o, const FlagTable& flags) {
  if (auto st = meshing::validateMeshingParams(o.meshing); !st.ok())
    return reportError(onFlag(flags, st.error()));
  terrain::TerrainModel model;
  std::string source;
  if (!o.model.empty()) {
    auto text = readFile(o.model);
    if (!text.ok()) return reportError(text.error());
    auto parsed = terrain::parseTerrainModel(*text);
    if (!parsed.ok())
      return reportError(
          Error{parsed.error().code, o.model + ": " + parsed.error().where, parsed.error().detail});
    model = std::move(parsed).value();
    source = o.model;
  } else {
    storage::OpenOptions open;
    open.create = false;
    auto opened = storage::Atlas::open(o.db, open);
    if (!opened.ok()) return reportError(opened.error());
    auto active = (*opened)->activeTerrainModel();
    if (!active.ok()) return reportError(active.error());
    if (!*active) return reportError(Error::notFound("model", o.db + " has no active model"));
    model = (*active)->model;
    source = o.db + " model version " + std::to_string((*active)->version);
  }
  auto campaigns = meshCampaigns(o.campaigns, o.meshing, o.threads, false);
  if (!campaigns.ok()) return reportError(campaigns.error());

  std::printf("model: %s%s%s\n", source.c_str(), model.note.empty() ? "" : " - ",
              model.note.c_str());
  Confusion scans;
  for (const MeshedCampaign& c : *campaigns)
    for (const MeshedLabelledScan& s : c.scans)
      scans.add(s.label, terrain::classifyScan(model, s.statistics).terrain_class);
  scans.print("per scan");
  // The source work's Table 2, as these campaigns have it: the mean of the
  // paper's seven statistics per labelled class.
  {
    std::array<Eigen::VectorXd, K> sum;
    std::array<std::size_t, K> count{};
    for (auto& v : sum)
      v = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(terrain::scanFeatureNames().size()));
    for (const MeshedCampaign& c : *campaigns) {
      for (const MeshedLabelledScan& s : c.scans) {
        sum[static_cast<std::size_t>(s.label)] += terrain::scanFeatures(s.statistics);
        ++count[static_cast<std::size_t>(s.label)];
      }
    }
    std::printf(
        "mean statistics per labelled class (the source work's Table 2):\n  %-22s %10s %10s %10s\n",
        "", "flat", "hill", "obstacles");
    for (Eigen::Index f = 0; f < 7; ++f) {
      std::printf("  %-22s", terrain::scanFeatureNames()[static_cast<std::size_t>(f)].c_str());
      for (int k = 0; k < K; ++k) {
        std::printf(" %10.1f", count[k] ? sum[k][f] / static_cast<double>(count[k]) : 0.0);
      }
      std::printf("\n");
    }
  }

  if (!model.has_cells) {
    std::printf("per cell: the model has no cell classifier\n");
    return 0;
  }
  Confusion cells;
  std::size_t truth_cells = 0;
  for (const MeshedCampaign& c : *campaigns) {
    if (!c.truth) {
      std::printf("per cell: %s has no classes.asc; skipped\n", c.dir.string().c_str());
      continue;
    }
    const DemGrid& t = *c.truth;
    const terrain::GroundGrid grid = terrain::GroundGrid::covering(
        t.x0_m, t.y0_m, t.x0_m + static_cast<double>(t.ncols) * t.cell_m,
        t.y0_m + static_cast<double>(t.nrows) * t.cell_m, model.cell_grid.cell_m);
    terrain::ClassMapBuilder builder(grid, model);
    for (std::size_t i = 0; i < c.scans.size(); ++i) {
      builder.add(c.scans[i].mesh, c.scans[i].meta.T_WS, c.scans[i].meta.captured_at_ms,
                  static_cast<std::int64_t>(i));
    }
    const terrain::ClassMap map = builder.finish();
    for (std::size_t i = 0; i < grid.cellCount(); ++i) {
      const auto truth =
          truthOfCell(t, grid.x0_m + static_cast<double>(i % grid.cols) * grid.cell_m,
                      grid.y0_m + static_cast<double>(i / grid.cols) * grid.cell_m, grid.cell_m);
      if (!truth) continue;
      ++truth_cells;
      if (map.classes[i] == terrain::kUnobservedCell) continue;
      cells.add(*truth, static_cast<TerrainClass>(map.classes[i]));
    }
  }
  std::printf("per cell (%g m, the per-cell rule picks a scan): %zu of %zu site cells observed\n",
              model.cell_grid.cell_m, cells.total(), truth_cells);
  cells.print("per cell");
  return 0;
}

Status finishEvalUsage(const EvalCommand& cmd) {
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("eval", "unexpected argument '" + cmd.app->remaining().front() +
                                      "' (see atlas eval --help)");
  }
  if (cmd.options.campaigns.empty())
    return Error::invalid("--campaign", "required: at least one labelled campaign");
  if (cmd.options.db.empty() == cmd.options.model.empty()) {
    return Error::invalid("eval", "required: exactly one of --db ATLAS and --model MODEL.json");
  }
  if (cmd.options.threads > 256) return Error::invalid("--threads", "at most 256");
  return {};
}

}  // namespace

void addTrainCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<TrainCommand>();
  TrainOptions& o = cmd->options;
  CLI::App* app = root.add_subcommand(
      "train",
      "Fit the terrain classifiers on labelled simulator campaigns (atlas simulate --campaign N "
      "--dem): every scan "
      "is meshed, its statistics and its label give the per-scan classifier, its ground cells and "
      "classes.asc the "
      "per-cell one; the model kind and regularisation are chosen by cross-validation. Writes the "
      "model to --out "
      "and/or stores it in --db as the new active version, re-labelling every submap.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("--campaign", o.campaigns, "Labelled campaign folders (required)")
      ->type_name("DIR...");
  app->add_option("--db", o.db, "Store the model in this atlas and make it active")
      ->type_name("ATLAS");
  app->add_option("--out", o.out, "Write the model as JSON here")->type_name("MODEL.json");
  addNumber(*app, cmd->flags, "--seed", "train.seed", o.seed,
            "Shuffles the cross-validation folds");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing workers; 0 = one per core");
  addNumber(*app, cmd->flags, "--cell-m", "cells.cell_m", o.cells.cell_m, "Ground cell side, m");
  addNumber(*app, cmd->flags, "--min-coverage", "cells.min_coverage", o.cells.min_coverage,
            "Share of a cell a scan must cover to label it");
  addNumber(*app, cmd->flags, "--neighbourhood-m", "cells.neighbourhood_m", o.cells.neighbourhood_m,
            "Radius of the cells' local-rise feature, m");
  app->callback([cmd, &runner] {
    runner =
        runnerFor(finishTrainUsage(*cmd), [cmd] { return runTrain(cmd->options, cmd->flags); });
  });
}

void addClassifyCommand(CLI::App& root, CommandRunner& runner) {
  auto db = std::make_shared<std::string>();
  auto app_ptr = std::make_shared<CLI::App*>(nullptr);
  CLI::App* app = root.add_subcommand("classify",
                                      "Re-label every submap of the atlas with its active model, "
                                      "from each submap's current statistics "
                                      "(in the site frame at its current pose).");
  *app_ptr = app;
  app->allow_extras();
  app->add_option("--db", *db, "The atlas file (required)")->type_name("ATLAS");
  app->callback([db, app_ptr, &runner] {
    Status usage;
    if (!(*app_ptr)->remaining().empty()) {
      usage = Error::invalid("classify", "unexpected argument '" + (*app_ptr)->remaining().front() +
                                             "' (see atlas classify --help)");
    } else if (db->empty()) {
      usage = Error::invalid("--db", "required: the atlas file");
    } else if (!std::filesystem::exists(*db)) {
      usage = Error::notFound(*db, "no such atlas");
    }
    runner = runnerFor(std::move(usage), [db] { return runClassify(*db); });
  });
}

void addEvalCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<EvalCommand>();
  EvalOptions& o = cmd->options;
  CLI::App* app =
      root.add_subcommand("eval",
                          "Score a class model on labelled campaigns it was not "
                          "trained on (another simulator seed): per-scan "
                          "accuracy, per-class precision and recall and the confusion "
                          "matrix, then the same per ground cell against "
                          "the campaign's classes.asc (the per-cell rule picks the scan that "
                          "labels a cell: the finest over its centre, then the newest).");
  cmd->app = app;
  app->allow_extras();
  app->add_option("--db", o.db, "Score this atlas's active model")->type_name("ATLAS");
  app->add_option("--model", o.model, "Score this model file (atlas train --out)")
      ->type_name("MODEL.json");
  app->add_option("--campaign", o.campaigns, "Labelled campaign folders (required)")
      ->type_name("DIR...");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing workers; 0 = one per core");
  app->callback([cmd, &runner] {
    runner = runnerFor(finishEvalUsage(*cmd), [cmd] { return runEval(cmd->options, cmd->flags); });
  });
}

}  // namespace ta::tools
