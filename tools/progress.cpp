#include "progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace ta::tools {

Progress::Progress(std::string what, std::size_t total)
    : what_(std::move(what)), total_(total), tty_(::isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() {
  if (tty_ && drawn_) std::fputc('\n', stderr);
}

void Progress::setTotal(std::size_t total) {
  std::lock_guard lock(mu_);
  total_ = total;
}

void Progress::update(std::size_t done) {
  std::lock_guard lock(mu_);
  draw(done);
}

void Progress::draw(std::size_t done) {
  const auto now = std::chrono::steady_clock::now();
  const double seconds = std::chrono::duration<double>(now - start_).count();
  const double rate = seconds > 0 ? static_cast<double>(done) / seconds : 0.0;
  if (tty_) {
    // At most 20 redraws a second, and always the last.
    if (done != total_ && now - last_draw_ < std::chrono::milliseconds(50)) return;
    last_draw_ = now;
    constexpr int kWidth = 30;
    const double share =
        total_ ? std::min(1.0, static_cast<double>(done) / static_cast<double>(total_)) : 1.0;
    const int filled = static_cast<int>(share * kWidth);
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.resize(kWidth, '.');
    std::fprintf(stderr, "\r[%s] %zu/%zu %s  %.1f/s  %.0f s ", bar.c_str(), done, total_,
                 what_.c_str(), rate, seconds);
    drawn_ = true;
  } else {
    const std::size_t every = std::max<std::size_t>(1, total_ / 10);
    if (done != total_ && done < last_reported_ + every) return;
    last_reported_ = done;
    std::fprintf(stderr, "%zu/%zu %s (%.1f/s)\n", done, total_, what_.c_str(), rate);
  }
  std::fflush(stderr);
}

}  // namespace ta::tools
