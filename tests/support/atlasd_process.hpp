#pragma once
// Starts a real atlasd on a loopback port chosen by the kernel (port 0) and
// stops it with a signal; for integration tests only.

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
                const std::vector<std::string>& args = {}, const AtlasdLog& log = {}) {
    int out[2];
    if (pipe(out) != 0) throw std::runtime_error("pipe failed");
    pid_ = fork();
    if (pid_ < 0) throw std::runtime_error("fork failed");
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      close(out[0]);
      close(out[1]);
      if (!log.stderr_path.empty()) {
        const int err = open(log.stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (err < 0) _exit(126);
        dup2(err, STDERR_FILENO);
        close(err);
      }
      std::vector<std::string> all = {binary, "--db", db_path, "--listen", "127.0.0.1:0",
                                      "--log-level", log.level};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(binary.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    stdout_ = fdopen(out[0], "r");
    char line[256];
    // The first stdout line is "atlasd listening on http://HOST:PORT".
    if (!std::fgets(line, sizeof line, stdout_)) {
      stop(SIGKILL);
      throw std::runtime_error("atlasd exited before listening");
    }
    const std::string text(line);
    const auto colon = text.rfind(':');
    port_ = static_cast<unsigned short>(std::stoi(text.substr(colon + 1)));
  }

  ~AtlasdProcess() {
    if (pid_ > 0) stop(SIGKILL);
    if (stdout_) std::fclose(stdout_);
  }

  unsigned short port() const { return port_; }
  pid_t pid() const { return pid_; }

  // Sends `sig` and waits up to `timeout`; returns the exit status as
  // waitpid reports it, or -1 if it did not exit in time (then it is killed).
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
  unsigned short port_ = 0;
};

}  // namespace ta::test
