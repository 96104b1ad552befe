// `atlas levels show|set --db ATLAS`: the levels of detail the atlas makes
// for each scan it meshes (schema/0010): their promises in metres. Stored
// submaps keep the levels they have until a compaction.

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct LevelsOptions {
  std::string db;
  std::vector<double> max_errors_m;
  bool none = false;
};

void printLevels(const std::vector<double>& levels) {
  std::printf("level_max_errors_m:");
  if (levels.empty()) std::printf(" none");
  for (const double e : levels) std::printf(" %g", e);
  std::printf("\n");
}

int runLevelsSet(const LevelsOptions& o) {
  if (o.none == !o.max_errors_m.empty())
    return reportError(Error::invalid("--max-errors-m", "give the levels or --none, one of them"));
  // Made when missing: an atlas's levels are set before its first ingest.
  auto atlas = storage::Atlas::open(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  if (auto st = (*atlas)->setLevelMaxErrors(o.max_errors_m); !st.ok()) {
    Error e = st.error();
    e.where = "--max-errors-m";
    return reportError(e);
  }
  printLevels(o.max_errors_m);
  return 0;
}

int runLevelsShow(const LevelsOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!atlas.ok()) return reportError(atlas.error());
  auto levels = (*atlas)->levelMaxErrors();
  if (!levels.ok()) return reportError(levels.error());
  printLevels(*levels);
  return 0;
}

}  // namespace

void addLevelsCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* app = root.add_subcommand(
      "levels", "The levels of detail made for each scan meshed: their promises, metres");
  app->require_subcommand(1);
  auto o = std::make_shared<LevelsOptions>();
  CLI::App* set = app->add_subcommand(
      "set", "Set them for the scans meshed from now on (stored submaps keep theirs)");
  set->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
  set->add_option("--max-errors-m", o->max_errors_m,
                  "Each level's promise, metres, ascending, comma-separated (0.05,0.2,1)")
      ->delimiter(',')
      ->type_name("M,...");
  set->add_flag("--none", o->none, "Make no levels");
  set->callback([o, &runner] { runner = [o] { return runLevelsSet(*o); }; });
  auto s = std::make_shared<LevelsOptions>();
  CLI::App* show = app->add_subcommand("show", "The levels the atlas makes");
  show->add_option("--db", s->db, "The atlas file")->type_name("ATLAS")->required();
  show->callback([s, &runner] { runner = [s] { return runLevelsShow(*s); }; });
}

}  // namespace ta::tools
