#pragma once
// Starts a real atlasd on a loopback port chosen by the kernel (port 0) and
// stops it with a signal; for integration tests only.

#include <signal.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/child_process.hpp"

namespace ta::test {

// The atlasd under test; server_tests defines TA_ATLASD_PATH (tests/CMakeLists.txt).
inline const std::string kAtlasd = TA_ATLASD_PATH;

// Where atlasd's log goes: the test's stderr by default, or a file the test
// reads back (to check what is logged, and what never is).
struct AtlasdLog {
  std::string level = "warn";
  std::string stderr_path;  // empty: inherit the test's stderr
};

class AtlasdProcess {
 public:
  // `args` are extra command-line options after --db and --listen.
  AtlasdProcess(const std::string& binary, const std::string& db_path,
                const std::vector<std::string>& args = {}, const AtlasdLog& log = {})
      : child_(binary, withDefaults(db_path, log, args),
               log.stderr_path.empty() ? ChildStderr{}
                                       : ChildStderr{ChildStderr::kFile, log.stderr_path}) {
    char line[256];
    // The first stdout line is "atlasd listening on http://HOST:PORT".
    if (!std::fgets(line, sizeof line, child_.out())) {
      child_.stop(SIGKILL);
      throw std::runtime_error("atlasd exited before listening");
    }
    const std::string text(line);
    const auto colon = text.rfind(':');
    port_ = static_cast<unsigned short>(std::stoi(text.substr(colon + 1)));
  }

  unsigned short port() const { return port_; }
  pid_t pid() const { return child_.pid(); }

  // Sends `sig` and waits up to `timeout`; returns the exit status as
  // waitpid reports it, or -1 if it did not exit in time (then it is killed).
  int stop(int sig = SIGTERM, std::chrono::milliseconds timeout = std::chrono::seconds(15)) {
    return child_.stop(sig, timeout);
  }

 private:
  static std::vector<std::string> withDefaults(const std::string& db_path, const AtlasdLog& log,
                                               const std::vector<std::string>& args) {
    std::vector<std::string> all = {"--db",        db_path,       "--listen",
                                    "127.0.0.1:0", "--log-level", log.level};
    all.insert(all.end(), args.begin(), args.end());
    return all;
  }

  ChildProcess child_;
  unsigned short port_ = 0;
};

}  // namespace ta::test
