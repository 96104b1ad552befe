#pragma once
// Progress of long offline work on stderr: a bar redrawn in place on a
// terminal, a plain line about every tenth of the way in a log.

#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace ta::tools {

class Progress {
 public:
  // `what` names the units ("scans", "submaps"); total may grow later.
  Progress(std::string what, std::size_t total);
  ~Progress();  // ends the bar's line on a terminal
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void setTotal(std::size_t total);
  // Thread-safe: `done` units so far.
  void update(std::size_t done);

 private:
  void draw(std::size_t done);
  std::string what_;
  std::size_t total_;
  bool tty_;
  std::mutex mu_;
  std::size_t last_reported_ = 0;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace ta::tools
