// `atlas copy --from ATLAS --to ATLAS`: a whole atlas into a new or empty one,
// either backend to either (ta/storage/copy.hpp says what is carried and how
// it is verified). Progress on stderr; on success one line per table and the
// check's summary on stdout. Exit 0 when copied, the error's code otherwise
// (1 for a destination that is not empty, 3 for a missing source, 4 for a
// copy that fails its digest or its check); the destination is then as it
// was found.

#include "ta/storage/copy.hpp"

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "progress.hpp"

namespace ta::tools {
namespace {

struct CopyOptions {
  std::string from;
  std::string to;
};

int runCopy(const CopyOptions& o) {
  std::unique_ptr<Progress> progress;
  std::string phase;
  auto report = storage::copyAtlas(
      o.from, o.to, [&](std::string_view now, std::size_t done, std::size_t total) {
        if (now != phase) {
          phase = now;
          progress.reset();
          progress =
              std::make_unique<Progress>(phase == "copy" ? "rows copied" : "items checked", total);
        }
        progress->update(done);
      });
  progress.reset();
  if (!report.ok()) return reportError(report.error());
  for (const auto& t : report->tables) {
    std::printf("%-16s %zu row%s\n", t.table.c_str(), t.rows, t.rows == 1 ? "" : "s");
  }
  std::printf(
      "%s: copied (%zu rows, %.1f MB); check ok (%zu submaps, %zu raw scans, %zu DEM tiles, %zu "
      "one-way only); digest equal to the source's\n",
      o.to.c_str(), report->rows, static_cast<double>(report->bytes) / 1e6,
      report->check.submaps_checked, report->check.scans_checked, report->check.dem_tiles_checked,
      report->check.warnings.size());
  return 0;
}

}  // namespace

void addCopyCommand(CLI::App& root, CommandRunner& runner) {
  auto o = std::make_shared<CopyOptions>();
  CLI::App* app = root.add_subcommand(
      "copy",
      "Copy a whole atlas into a new or empty one, SQLite or PostgreSQL either way: every row with "
      "its ids, versions, times, blobs and checksums (a lease held in the source is not carried: "
      "its scan is claimable in the copy). The source is read in one snapshot (atlasd may run "
      "beside it); the destination is written in one transaction that commits only when every "
      "table's digest equals the source's and `atlas check` of the copy passes.");
  app->add_option("--from", o->from, "The atlas to copy (a SQLite file or a postgresql:// URL)")
      ->type_name("ATLAS")
      ->required();
  app->add_option("--to", o->to,
                  "Where to copy it: a new SQLite file or an empty one, or an empty PostgreSQL "
                  "database (postgresql:// URL)")
      ->type_name("ATLAS")
      ->required();
  app->callback([o, &runner] { runner = [o] { return runCopy(*o); }; });
}

}  // namespace ta::tools
