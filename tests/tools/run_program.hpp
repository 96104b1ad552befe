#pragma once
// Runs a program (atlas, node, gdalinfo, gdal_translate) as a child process,
// capturing what it prints on stdout and stderr together, and kills it with
// SIGKILL if it has not exited by a deadline. No shell, so arguments need no
// quoting.

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "support/child_process.hpp"

namespace ta::test {

struct Run {
  std::string output;  // everything the child wrote to stdout and stderr
  int status = 0;      // as waitpid reports it
  bool killed = false;
  int exit_code = -1;  // -1 when it did not exit normally
};

// Runs `program args...`; kills it with SIGKILL after `kill_after` unless it
// exits first.
inline Run runProgram(const std::string& program, const std::vector<std::string>& args,
                      std::chrono::milliseconds kill_after = std::chrono::minutes(10)) {
  ChildProcess child(program, args, ChildStderr{ChildStderr::kWithStdout, ""});
  const int fd = fileno(child.out());
  Run run;
  const auto deadline = std::chrono::steady_clock::now() + kill_after;
  char buf[4096];
  bool open_pipe = true;
  while (open_pipe) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      kill(child.pid(), SIGKILL);
      run.killed = true;
      break;
    }
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0)
      open_pipe = false;
    else
      run.output.append(buf, static_cast<std::size_t>(n));
  }
  // What the child wrote before it died is still in the pipe.
  while (true) {
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    run.output.append(buf, static_cast<std::size_t>(n));
  }
  run.status = child.wait();
  REQUIRE(run.status != -1);
  if (WIFSIGNALED(run.status) && WTERMSIG(run.status) == SIGKILL) run.killed = true;
  if (WIFEXITED(run.status)) run.exit_code = WEXITSTATUS(run.status);
  return run;
}

// The exit code of a run that exited (-1 if it was killed).
inline int exitCode(const Run& run) {
  return run.exit_code;
}

}  // namespace ta::test
