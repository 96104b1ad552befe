// `atlas info --db ATLAS`: what an atlas holds, one "key: value" per line
// (scripts grep it; `make run` seeds an atlas whose scans line reads 0).

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct InfoOptions {
  std::string db;
};

int runInfo(const InfoOptions& o) {
  auto opened = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!opened.ok()) return reportError(opened.error());
  auto s = (*opened)->summary();
  if (!s.ok()) return reportError(s.error());
  auto version = (*opened)->schemaVersion();
  if (!version.ok()) return reportError(version.error());
  std::printf("atlas: %s\nschema_version: %d\n", o.db.c_str(), *version);
  const std::size_t scans = s->scans_queued + s->scans_processing + s->scans_done + s->scans_failed;
  std::printf(
      "scans: %zu\nscans_queued: %zu\nscans_processing: %zu\nscans_done: %zu\nscans_failed: %zu\n",
      scans, s->scans_queued, s->scans_processing, s->scans_done, s->scans_failed);
  std::printf("submaps: %zu\n", s->submaps);
  if (s->submaps > 0) {
    std::printf("extent_w: [%.3f, %.3f, %.3f] .. [%.3f, %.3f, %.3f]\n", s->extent_w.min_m.x(),
                s->extent_w.min_m.y(), s->extent_w.min_m.z(), s->extent_w.max_m.x(),
                s->extent_w.max_m.y(), s->extent_w.max_m.z());
  }
  std::printf("classes: flat %zu, hill %zu, obstacles %zu, unclassified %zu\n", s->class_counts[0],
              s->class_counts[1], s->class_counts[2], s->unclassified);
  if (s->dem) {
    std::printf("dem: %zu x %zu cells of %g m from (%g, %g), from %s\n", s->dem->ncols,
                s->dem->nrows, s->dem->cell_m, s->dem->x0_m, s->dem->y0_m, s->dem->source.c_str());
  } else {
    std::printf("dem: none\n");
  }
  auto site = (*opened)->site();
  if (!site.ok()) return reportError(site.error());
  if (*site) {
    std::printf("site: %s on %s at %.9g, %.9g, %.6g m, crs %s\n", (*site)->name.c_str(),
                (*site)->body.c_str(), (*site)->latitude_deg, (*site)->longitude_deg,
                (*site)->height_m, (*site)->crs.c_str());
  } else {
    std::printf("site: none\n");
  }
  return 0;
}

}  // namespace

void addInfoCommand(CLI::App& root, CommandRunner& runner) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* app = root.add_subcommand(
      "info", "What an atlas holds: scans by status, submaps, extent, classes, DEM, site");
  app->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
  app->callback([o, &runner] { runner = [o] { return runInfo(*o); }; });
}

}  // namespace ta::tools
