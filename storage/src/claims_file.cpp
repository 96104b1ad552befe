// The claim holders' lock (claims_file.hpp).
#include "claims_file.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace ta::storage {
namespace {

Result<int> openClaimsFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return Error::io("claims", "cannot open " + path + ": " + std::strerror(errno));
  return fd;
}

}  // namespace

Result<ClaimsFile> ClaimsFile::share(const std::string& atlas_path) {
  const std::string path = atlas_path + ".claims";
  TA_ASSIGN_OR_RETURN(const int fd, openClaimsFile(path));
  int rc = 0;
  do {
    rc = flock(fd, LOCK_SH);
  } while (rc != 0 && errno == EINTR);
  if (rc != 0) {
    const int err = errno;
    ::close(fd);
    return Error::io("claims", "cannot lock " + path + ": " + std::strerror(err));
  }
  return ClaimsFile(fd);
}

Result<std::optional<ClaimsFile>> ClaimsFile::tryExclusive(const std::string& atlas_path) {
  const std::string path = atlas_path + ".claims";
  TA_ASSIGN_OR_RETURN(const int fd, openClaimsFile(path));
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == EWOULDBLOCK) return std::optional<ClaimsFile>();
    return Error::io("claims", "cannot lock " + path + ": " + std::strerror(err));
  }
  return std::optional<ClaimsFile>(ClaimsFile(fd));
}

ClaimsFile::ClaimsFile(ClaimsFile&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

ClaimsFile& ClaimsFile::operator=(ClaimsFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

ClaimsFile::~ClaimsFile() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace ta::storage
