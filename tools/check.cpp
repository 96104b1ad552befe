// `atlas check --db ATLAS`: the atlas verified end to end (SQLite integrity,
// the spatial index against the submaps, every mesh blob's checksum and
// decode, every kept raw scan's payload hash, every DEM tile's checksum, the
// checksum of every submap row's small blobs and their slope histograms
// adding up, every graph edge's covariance and model's parameters against
// their checksums, every stored pose, box and graph edge within the bounds of
// ta/core/bounds.hpp).
// Exit 0 when sound, 4 when anything is wrong (each finding printed) and when
// the file cannot be read as an atlas at all (not SQLite, a damaged SQLite
// header, a schema version that disagrees with itself), as other errors
// otherwise (2 for a sound atlas of another schema version).
// Submaps whose direction (b) of the bound is unknown ("one-way only") are
// listed as warnings: the atlas is sound, so they do not change the exit code.

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "progress.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct CheckOptions {
  std::string db;
};

int runCheck(const CheckOptions& o) {
  // Never create or migrate what is being checked.
  auto opened = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!opened.ok()) return reportError(opened.error());
  std::unique_ptr<Progress> progress;
  auto report = (*opened)->check([&](std::size_t done, std::size_t total) {
    if (!progress) progress = std::make_unique<Progress>("items", total);
    progress->update(done);
  });
  progress.reset();
  if (!report.ok()) return reportError(report.error());
  for (const auto& issue : report->issues)
    std::printf("%s: %s\n", issue.where.c_str(), issue.detail.c_str());
  for (const auto& warning : report->warnings)
    std::printf("%s: warning: %s\n", warning.where.c_str(), warning.detail.c_str());
  std::printf(
      "%s: %s (%zu submaps, %zu raw scans checked, %zu DEM tiles checked, %zu problem%s, %zu "
      "one-way only)\n",
      o.db.c_str(), report->ok() ? "ok" : "CORRUPT", report->submaps_checked, report->scans_checked,
      report->dem_tiles_checked, report->issues.size(), report->issues.size() == 1 ? "" : "s",
      report->warnings.size());
  return report->ok() ? 0 : exitCodeFor(ErrorCode::kCorrupt);
}

}  // namespace

void addCheckCommand(CLI::App& root, CommandRunner& runner) {
  auto o = std::make_shared<CheckOptions>();
  CLI::App* app = root.add_subcommand(
      "check",
      "Verify an atlas: PRAGMA integrity_check, the R*Tree against the submap boxes, every mesh "
      "blob's checksum "
      "and decode, every kept raw scan's payload hash, every DEM tile's checksum, the checksums of "
      "submap rows' covariances and slope histograms, graph edges' covariances and models' "
      "parameters, stored poses, boxes and graph edges within the bounds. Lists the submaps whose "
      "surface_error_m is unknown "
      "as \"one-way only\" (a "
      "warning: "
      "only direction (a) of the bound was ever proven for them; compact them from their raw "
      "scans). Exit 0 when sound (warnings or not), 4 when not (a damaged SQLite header or schema "
      "version included), 2 for a sound atlas at an older or newer schema version.");
  app->add_option("--db", o->db, "The atlas (a SQLite file or a postgresql:// URL)")
      ->type_name("ATLAS")
      ->required();
  app->callback([o, &runner] { runner = [o] { return runCheck(*o); }; });
}

}  // namespace ta::tools
