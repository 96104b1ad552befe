#pragma once
// The one fork/exec helper of the tests: starts a program as a child process
// (execv, no shell, so arguments need no quoting) with its stdout on a pipe
// the test reads, and its stderr on the test's, on the same pipe, or in a
// file. Used by AtlasdProcess (support/atlasd_process.hpp) and runProgram
// (tools/run_program.hpp).

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace ta::test {

// Where the child's stderr goes.
struct ChildStderr {
  enum Kind { kInherit, kWithStdout, kFile };
  Kind kind = kInherit;
  std::string path;  // kFile: created or truncated
};

class ChildProcess {
 public:
  // Starts `program args...`. Throws std::runtime_error if the pipe or the
  // fork fails; a child that cannot open the stderr file exits 126, one
  // that cannot exec the program 127.
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const ChildStderr& err = {}) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) {
      close(out[0]);
      close(out[1]);
      throw std::runtime_error("fork failed");
    }
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      if (err.kind == ChildStderr::kWithStdout) dup2(out[1], STDERR_FILENO);
      close(out[0]);
      close(out[1]);
      if (err.kind == ChildStderr::kFile) {
        const int fd = open(err.path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd < 0) _exit(126);
        dup2(fd, STDERR_FILENO);
        close(fd);
      }
      std::vector<std::string> all = {program};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(program.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    stdout_ = fdopen(out[0], "r");
  }

  // A child still running is killed (SIGKILL) and reaped.
  ~ChildProcess() {
    if (pid_ > 0) stop(SIGKILL);
    if (stdout_) std::fclose(stdout_);
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  // The read end of the child's stdout (and stderr with kWithStdout). Read
  // it with stdio or, through fileno(), with read(2), not both.
  FILE* out() const { return stdout_; }

  // Waits for the child to exit; returns the status as waitpid reports it
  // (-1 if it was already reaped).
  int wait() {
    if (pid_ <= 0) return -1;
    int status = 0;
    if (waitpid(pid_, &status, 0) != pid_) status = -1;
    pid_ = -1;
    return status;
  }

  // Sends `sig` and waits up to `timeout`; returns the exit status as
  // waitpid reports it, or -1 if it did not exit in time (then it is
  // killed with SIGKILL and reaped).
  int stop(int sig = SIGTERM, std::chrono::milliseconds timeout = std::chrono::seconds(15)) {
    if (pid_ <= 0) return -1;
    kill(pid_, sig);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    while (true) {
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) break;
      if (std::chrono::steady_clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        pid_ = -1;
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    pid_ = -1;
    return status;
  }

 private:
  pid_t pid_ = -1;
  FILE* stdout_ = nullptr;
};

}  // namespace ta::test
