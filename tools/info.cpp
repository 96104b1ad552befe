// `atlas info --db ATLAS`: what an atlas holds, one "key: value" per line
// (scripts grep it; `make run` seeds an atlas whose scans line reads 0);
// with --submap ID, that submap's levels of detail, a line each.

#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct InfoOptions {
  std::string db;
  std::int64_t submap = 0;  // --submap ID: that submap's levels of detail too
};

// One line a level: "level 0.2: 127 vertices, 127 triangles, 435 bytes,
// point_error_m 0.149, surface_error_m 0.197, measured_error_m 0.197".
int printSubmapLevels(storage::Atlas& atlas, SubmapId id) {
  auto levels = atlas.submapLevels(id);
  if (!levels.ok()) return reportError(levels.error());
  std::printf("submap: %lld\n", static_cast<long long>(id.value));
  for (const auto& l : *levels) {
    std::printf("level %g%s: %zu vertices, %zu triangles, %zu bytes, point_error_m %.6g, ",
                l.max_error_m, l.coarse ? "" : " (own)", l.vertices, l.triangles, l.mesh_bytes,
                l.point_error_m);
    if (l.surface_error_m) {
      std::printf("surface_error_m %.6g, ", *l.surface_error_m);
    } else {
      std::printf("surface_error_m unknown, ");
    }
    std::printf("measured_error_m %.6g\n", l.measuredErrorM());
  }
  return 0;
}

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
  auto levels = (*opened)->levelMaxErrors();
  if (!levels.ok()) return reportError(levels.error());
  std::printf("level_max_errors_m:");
  if (levels->empty()) std::printf(" none");
  for (const double e : *levels) std::printf(" %g", e);
  std::printf("\n");
  if (o.submap > 0) return printSubmapLevels(**opened, SubmapId{o.submap});
  return 0;
}

}  // namespace

void addInfoCommand(CLI::App& root, CommandRunner& runner) {
  auto o = std::make_shared<InfoOptions>();
  CLI::App* app = root.add_subcommand(
      "info", "What an atlas holds: scans by status, submaps, extent, classes, DEM, site");
  app->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
  app->add_option("--submap", o->submap,
                  "Also list this submap's levels of detail: counts, bytes and both errors")
      ->type_name("ID");
  app->callback([o, &runner] { runner = [o] { return runInfo(*o); }; });
}

}  // namespace ta::tools
