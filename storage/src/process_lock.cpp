// The writer's lock on a file (process_lock.hpp).
#include "ta/storage/process_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

#include "database.hpp"
#include "ta/core/time.hpp"

namespace ta::storage {
namespace {

// What the lock file says of its holder.
std::string holderOf(int fd) {
  char buf[256] = {};
  const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
  std::string text = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text.empty() ? "a process that has not written its name yet" : text;
}

}  // namespace

Result<ProcessLock> ProcessLock::acquire(const std::string& path, const std::string& holder,
                                         const std::string& what) {
  // A PostgreSQL atlas is shared by design: several atlasd and workers on
  // several hosts, kept apart by the database's own locks, not a file.
  if (isPostgresUrl(path)) return ProcessLock(-1);
  const std::string lock_path = path + ".lock";
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Error::io(what, "cannot open " + lock_path + ": " + std::strerror(errno));
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::string other = err == EWOULDBLOCK ? holderOf(fd) : std::string();
    ::close(fd);
    if (err != EWOULDBLOCK)
      return Error::io(what, "cannot lock " + lock_path + ": " + std::strerror(err));
    return Error::busy(what, path + " is in use by another " + holder + " (" + other +
                                 "); wait for it to finish or stop it");
  }
  const std::string me =
      holder + " pid " + std::to_string(getpid()) + ", since " + formatRfc3339(nowMs()) + "\n";
  // Best effort: the lock is what excludes, the text only names the holder.
  if (ftruncate(fd, 0) == 0) static_cast<void>(pwrite(fd, me.data(), me.size(), 0));
  return ProcessLock(fd);
}

ProcessLock::ProcessLock(ProcessLock&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

ProcessLock& ProcessLock::operator=(ProcessLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

ProcessLock::~ProcessLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace ta::storage
