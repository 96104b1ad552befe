// `atlas`: the offline command line (simulate, mesh, ingest, push, check, dem, info, token, ...).
#include <cstdio>
#include <iostream>
#include <string>

#include "command.hpp"
#include "ta/core/version.hpp"

namespace ta::tools {

int reportError(const Error& error) {
  std::cerr << "atlas: " << error.message() << "\n";
  return exitCodeFor(error.code);
}

CommandRunner runnerFor(Status usage, CommandRunner run) {
  if (usage.ok()) return run;
  return [error = usage.error()] { return reportError(error); };
}

}  // namespace ta::tools

int main(int argc, char** argv) {
  CLI::App app{"atlas: offline tools for the terrain atlas"};
  app.set_version_flag("--version", "atlas " + std::string(ta::kVersion));
  app.require_subcommand(1);
  ta::tools::CommandRunner runner;
  ta::tools::addSimulateCommand(app, runner);
  ta::tools::addMeshCommand(app, runner);
  ta::tools::addIngestCommand(app, runner);
  ta::tools::addWorkerCommand(app, runner);
  ta::tools::addPushCommand(app, runner);
  ta::tools::addCheckCommand(app, runner);
  ta::tools::addCopyCommand(app, runner);
  ta::tools::addDemCommand(app, runner);
  ta::tools::addInfoCommand(app, runner);
  ta::tools::addSiteCommand(app, runner);
  ta::tools::addLevelsCommand(app, runner);
  ta::tools::addProfileCommand(app, runner);
  ta::tools::addTokenCommand(app, runner);
  ta::tools::addExportCommand(app, runner);
  ta::tools::addCompactCommand(app, runner);
  ta::tools::addReportCommand(app, runner);
  ta::tools::addTrainCommand(app, runner);
  ta::tools::addClassifyCommand(app, runner);
  ta::tools::addEvalCommand(app, runner);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the help or the message; its own codes for usage errors
    // (106, 114, ...) become ours (command.hpp): 2.
    return app.exit(e) == 0 ? ta::kExitOk : ta::kExitUsage;
  }
  if (!runner) return ta::kExitUsage;
  return runner();
}
