#pragma once
// A fault-injecting SQLite VFS (after maplibre-native's): it wraps the
// process's default VFS and, once armed, fails file writes as a full disk
// (SQLITE_FULL) or a failing device (SQLITE_IOERR_WRITE) would, after a
// budget of bytes. So a test reaches the atlas's disk-full paths without a
// small mount or root.
//
// install() registers it as SQLite's default VFS (once per process): only
// connections opened after that go through it, so install it before opening
// the atlas under test. Disarmed, it passes every call through unchanged.

#include <cstddef>

namespace ta::test {

enum class WriteFault { kDiskFull, kIoError };

class FaultVfs {
 public:
  static void install();
  // From now on xWrite passes until `allowed_bytes` more bytes were written
  // through it (over every file: database, WAL, journals), then every call
  // fails with `fault`, writing nothing.
  static void arm(std::size_t allowed_bytes, WriteFault fault = WriteFault::kDiskFull);
  static void disarm();
  // xWrite calls that failed since the last arm().
  static std::size_t failedWrites();
};

// Armed for a scope.
class ArmedWriteFault {
 public:
  explicit ArmedWriteFault(std::size_t allowed_bytes, WriteFault fault = WriteFault::kDiskFull) {
    FaultVfs::install();
    FaultVfs::arm(allowed_bytes, fault);
  }
  ~ArmedWriteFault() { FaultVfs::disarm(); }
  ArmedWriteFault(const ArmedWriteFault&) = delete;
  ArmedWriteFault& operator=(const ArmedWriteFault&) = delete;
};

}  // namespace ta::test
