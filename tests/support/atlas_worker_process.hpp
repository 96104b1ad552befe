#pragma once
// An `atlas worker` child process (tools/worker.cpp) whose log lines (stdout
// and stderr) a thread collects as they come, for the test to wait on; for
// integration tests that share one atlas's queue between processes. The
// test binary defines TA_ATLAS_PATH (tests/CMakeLists.txt).

#include <signal.h>

#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"

namespace ta::test {

class AtlasWorkerProcess {
 public:
  // `atlas worker --db DB --threads 1 --lease-s 2 --no-levels --max-attempts 5`
  // and `extra`: one claim at a time, and a lease short enough that a killed
  // worker's scan comes back within a test's patience.
  explicit AtlasWorkerProcess(const std::string& db, const std::vector<std::string>& extra = {})
      : child_(TA_ATLAS_PATH, args(db, extra), {ChildStderr::kWithStdout, ""}), reader_([this] {
          char buf[1024];
          while (std::fgets(buf, sizeof buf, child_.out())) {
            std::lock_guard lock(mu_);
            lines_.emplace_back(buf);
            cv_.notify_all();
          }
        }) {}
  ~AtlasWorkerProcess() {
    child_.stop(SIGKILL);
    reader_.join();
  }
  AtlasWorkerProcess(const AtlasWorkerProcess&) = delete;
  AtlasWorkerProcess& operator=(const AtlasWorkerProcess&) = delete;

  // The first line containing `text`, waiting up to `timeout`; empty if none came.
  std::string waitFor(const std::string& text,
                      std::chrono::milliseconds timeout = std::chrono::seconds(120)) {
    std::unique_lock lock(mu_);
    std::string found;
    cv_.wait_for(lock, timeout, [&] {
      for (const auto& l : lines_) {
        if (l.find(text) != std::string::npos) {
          found = l;
          return true;
        }
      }
      return false;
    });
    return found;
  }
  std::string log() {
    std::lock_guard lock(mu_);
    std::string all;
    for (const auto& l : lines_) all += l;
    return all;
  }
  // Scan ids of its "stored scan=ID" lines.
  std::vector<std::string> stored() { return idsAfter(" stored scan="); }
  // Scan ids of its "claimed scan=ID" lines.
  std::vector<std::string> claimed() { return idsAfter(" claimed scan="); }
  pid_t pid() const { return child_.pid(); }
  int stop(int sig) { return child_.stop(sig, std::chrono::seconds(120)); }

 private:
  static std::vector<std::string> args(const std::string& db,
                                       const std::vector<std::string>& extra) {
    std::vector<std::string> a = {
        "worker",      "--db",           db, "--threads", "1", "--lease-s", "2",
        "--no-levels", "--max-attempts", "5"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  std::vector<std::string> idsAfter(const std::string& marker) {
    std::lock_guard lock(mu_);
    std::vector<std::string> ids;
    for (const auto& l : lines_) {
      const auto at = l.find(marker);
      if (at != std::string::npos) ids.push_back(l.substr(at + marker.size(), 36));
    }
    return ids;
  }

  ChildProcess child_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::string> lines_;
  std::thread reader_;
};

}  // namespace ta::test
