#pragma once
// One writer process at a time on a file: an flock(2) on FILE.lock, held
// while the ProcessLock lives. The kernel drops it when the process dies
// (SIGKILL included), so a restart takes it at once; the lock file names its
// holder, for the error a second process gets. atlasd holds one on its atlas,
// `atlas push` on its outbox. Offline `atlas` tools take none: SQLite's own
// locking keeps them safe beside atlasd. A postgresql:// atlas takes none
// either: several processes share it by design.

#include <string>

#include "ta/core/result.hpp"

namespace ta::storage {

class ProcessLock {
 public:
  // Takes the lock on `path` + ".lock" for `holder` (e.g. "atlasd"), which
  // the file then names with the pid and the time; kBusy naming what the
  // file says of the holder when another process has it, kIo when the lock
  // file cannot be made. `what` says what is locked, for the error ("atlas",
  // "outbox").
  static Result<ProcessLock> acquire(const std::string& path, const std::string& holder,
                                     const std::string& what);

  ProcessLock(ProcessLock&& other) noexcept;
  ProcessLock& operator=(ProcessLock&& other) noexcept;
  ProcessLock(const ProcessLock&) = delete;
  ProcessLock& operator=(const ProcessLock&) = delete;
  ~ProcessLock();

 private:
  explicit ProcessLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace ta::storage
