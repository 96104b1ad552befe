#pragma once
// How `atlas` subcommands plug in: each command file offers one add*Command
// that declares its typed options on a CLI11 subcommand and, when that
// subcommand is chosen, sets `runner` to the function that does the work and
// returns the process exit code. Only tools/main.cpp exits.

#include <CLI/CLI.hpp>
#include <functional>

#include "ta/cli/options.hpp"
#include "ta/core/exit_code.hpp"
#include "ta/core/result.hpp"

namespace ta::tools {

// The option helpers every command uses, from ta_cli (shared with atlasd).
using cli::addNumber;
using cli::FlagTable;
using cli::onFlag;
using cli::parsesAs;

using CommandRunner = std::function<int()>;

// Exit codes: the one table atlasd uses too (ta/core/exit_code.hpp).
using ta::exitCodeFor;

// Prints "atlas: <where>: <detail>" to stderr and returns exitCodeFor(code).
int reportError(const Error& error);

// What a subcommand's parse callback sets its runner to: `run` when the usage
// checks done after parsing passed, else a runner that reports their error.
CommandRunner runnerFor(Status usage, CommandRunner run);

void addSimulateCommand(CLI::App& root, CommandRunner& runner);

// `atlas mesh SCAN -o MESH.ply`: one scan through the meshing pipeline (tools/mesh.cpp).
void addMeshCommand(CLI::App& root, CommandRunner& runner);

// `atlas ingest PATH... --db ATLAS` (tools/ingest.cpp), `atlas check --db ATLAS`
// (tools/check.cpp), `atlas dem import FILE.asc --db ATLAS` (tools/dem.cpp).
void addIngestCommand(CLI::App& root, CommandRunner& runner);
// `atlas worker --db ATLAS`: meshes the queue beside atlasd (tools/worker.cpp).
void addWorkerCommand(CLI::App& root, CommandRunner& runner);
void addCheckCommand(CLI::App& root, CommandRunner& runner);
// `atlas copy --from ATLAS --to ATLAS` (tools/copy.cpp).
void addCopyCommand(CLI::App& root, CommandRunner& runner);
void addDemCommand(CLI::App& root, CommandRunner& runner);
void addInfoCommand(CLI::App& root, CommandRunner& runner);  // tools/info.cpp
// `atlas site set|show --db ATLAS` (tools/site.cpp).
void addSiteCommand(CLI::App& root, CommandRunner& runner);
// `atlas levels set|show --db ATLAS` (tools/levels.cpp).
void addLevelsCommand(CLI::App& root, CommandRunner& runner);
// `atlas profile set|show|list --db ATLAS` (tools/profile.cpp).
void addProfileCommand(CLI::App& root, CommandRunner& runner);

// `atlas token create|list|revoke --db ATLAS` (tools/token.cpp).
void addTokenCommand(CLI::App& root, CommandRunner& runner);

// `atlas export submap|region|dem|stats --db ATLAS -o FILE` (tools/export.cpp).
void addExportCommand(CLI::App& root, CommandRunner& runner);
// `atlas compact --db ATLAS` (tools/compact.cpp), `atlas report` (tools/report.cpp).
void addCompactCommand(CLI::App& root, CommandRunner& runner);
void addReportCommand(CLI::App& root, CommandRunner& runner);
// `atlas push PATH... --url URL --token TOKEN`, `atlas push --status` (tools/push.cpp).
void addPushCommand(CLI::App& root, CommandRunner& runner);
// `atlas train`, `atlas classify`, `atlas eval` (tools/classify.cpp).
void addTrainCommand(CLI::App& root, CommandRunner& runner);
void addClassifyCommand(CLI::App& root, CommandRunner& runner);
void addEvalCommand(CLI::App& root, CommandRunner& runner);

}  // namespace ta::tools
