#pragma once
// A fault-injecting SQLite VFS (after maplibre-native's): it wraps the
// process's default VFS and, once armed, fails file writes as a full disk
// (SQLITE_FULL) or a failing device (SQLITE_IOERR_WRITE) would, after a
// budget of bytes. So a test reaches the atlas's disk-full paths without a
// small mount or root.
//
// A FaultVfsScope makes it SQLite's default VFS for its lifetime: only
// connections opened meanwhile go through it, so begin the scope before
// opening the atlas under test. After the scope new connections go through
// the real VFS again, so nothing else in the process (PROJ keeps its own
// database open until exit) holds a file of ours. Disarmed, it passes every
// call through unchanged.

#include <cstddef>

namespace ta::test {

enum class WriteFault { kDiskFull, kIoError };

class FaultVfs {
 public:
  // Registers it (once per process) as the default VFS.
  static void install();
  // Makes the real VFS the default again; connections opened through ours
  // keep working (it stays registered).
  static void uninstall();
  // From now on xWrite passes until `allowed_bytes` more bytes were written
  // through it (over every file: database, WAL, journals), then every call
  // fails with `fault`, writing nothing.
  static void arm(std::size_t allowed_bytes, WriteFault fault = WriteFault::kDiskFull);
  static void disarm();
  // xWrite calls that failed since the last arm().
  static std::size_t failedWrites();
};

// The fault VFS as the default for a scope.
class FaultVfsScope {
 public:
  FaultVfsScope() { FaultVfs::install(); }
  ~FaultVfsScope() { FaultVfs::uninstall(); }
  FaultVfsScope(const FaultVfsScope&) = delete;
  FaultVfsScope& operator=(const FaultVfsScope&) = delete;
};

// Armed for a scope (the VFS must be installed: a FaultVfsScope).
class ArmedWriteFault {
 public:
  explicit ArmedWriteFault(std::size_t allowed_bytes, WriteFault fault = WriteFault::kDiskFull) {
    FaultVfs::arm(allowed_bytes, fault);
  }
  ~ArmedWriteFault() { FaultVfs::disarm(); }
  ArmedWriteFault(const ArmedWriteFault&) = delete;
  ArmedWriteFault& operator=(const ArmedWriteFault&) = delete;
};

}  // namespace ta::test
