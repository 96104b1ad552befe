#include "command.hpp"

namespace ta::tools {
void addSimulateCommand(CLI::App& root, CommandRunner& runner) {
  root.add_subcommand("simulate", "simulate scans of the Mars emulation site")->callback([&runner] {
    runner = [] { return 1; };
  });
}
}  // namespace ta::tools
