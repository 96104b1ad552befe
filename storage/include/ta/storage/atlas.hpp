#pragma once
// The atlas: one SQLite file holding scans, submaps, the coarse DEM and the
// atlas graph. Opening applies the embedded schema migrations in order.

#include <filesystem>
#include <memory>
#include <string>

#include "ta/meshing/result.hpp"

namespace ta::storage {

struct OpenOptions {
  bool create = true;      // create the file when it does not exist
  bool read_only = false;  // no migrations, no writes
};

class Atlas {
 public:
  // Opens (or creates) the atlas at `path` (":memory:" for a private in-memory
  // one) and brings its schema up to date in one transaction. An atlas whose
  // schema is newer than this program is refused with Error::unsupported; one
  // that is not SQLite with Error::corrupt. Nothing is changed on failure.
  static Result<std::unique_ptr<Atlas>> open(const std::string& path, const OpenOptions& options = {});
  ~Atlas();
  Atlas(const Atlas&) = delete;
  Atlas& operator=(const Atlas&) = delete;

  // The schema version the atlas is at (after open: latestSchemaVersion()).
  Result<int> schemaVersion();
  static int latestSchemaVersion();
  const std::string& path() const;

 private:
  struct Impl;
  explicit Atlas(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::storage
