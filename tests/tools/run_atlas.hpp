#pragma once
// Runs the `atlas` under test (TA_ATLAS_PATH, set by tests/CMakeLists.txt).

#include <chrono>
#include <string>
#include <vector>

#include "tools/run_program.hpp"

namespace ta::test {

// Runs `atlas args...`; kills it with SIGKILL after `kill_after` unless it
// exits first.
inline Run runAtlas(const std::vector<std::string>& args, std::chrono::milliseconds kill_after) {
  return runProgram(TA_ATLAS_PATH, args, kill_after);
}

}  // namespace ta::test
