#pragma once
// Who holds claims on an atlas file (Atlas::recoverInterrupted): every Atlas
// that claims scans keeps a shared flock(2) on ATLAS.claims while it is open;
// a recovery that gets it exclusive knows no claim is alive, on this host,
// the only one a SQLite atlas is shared on. The kernel drops a killed
// process's lock. Private to storage.

#include <optional>
#include <string>

#include "ta/core/result.hpp"

namespace ta::storage {

class ClaimsFile {
 public:
  // Opens `atlas_path` + ".claims" (made if missing) and takes a shared
  // lock on it, waiting while a recovery holds it exclusive. kIo when the
  // file cannot be opened or locked.
  static Result<ClaimsFile> share(const std::string& atlas_path);
  // The lock exclusive, on a description of its own (so it fails while this
  // process's own atlases hold it shared too), or nothing when another
  // holder has it. kIo as above.
  static Result<std::optional<ClaimsFile>> tryExclusive(const std::string& atlas_path);

  ClaimsFile(ClaimsFile&& other) noexcept;
  ClaimsFile& operator=(ClaimsFile&& other) noexcept;
  ClaimsFile(const ClaimsFile&) = delete;
  ClaimsFile& operator=(const ClaimsFile&) = delete;
  ~ClaimsFile();

 private:
  explicit ClaimsFile(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace ta::storage
