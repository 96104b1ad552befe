#include "support/fault_vfs.hpp"

#include <sqlite3.h>

#include <atomic>
#include <cassert>
#include <cstdint>
#include <mutex>

namespace ta::test {
namespace {

sqlite3_vfs* g_real = nullptr;  // the default VFS when install() ran
sqlite3_vfs g_vfs{};
std::atomic<bool> g_armed{false};
std::atomic<std::int64_t> g_budget_bytes{0};
std::atomic<int> g_fault_rc{SQLITE_FULL};
std::atomic<std::size_t> g_failed{0};

// Our file: the real VFS's file follows it in the memory SQLite gives xOpen
// (szOsFile covers both).
struct FaultFile {
  sqlite3_file base;
  sqlite3_file* real;
};

sqlite3_file* realOf(sqlite3_file* f) {
  return reinterpret_cast<FaultFile*>(f)->real;
}

int faultClose(sqlite3_file* f) {
  return realOf(f)->pMethods->xClose(realOf(f));
}
int faultRead(sqlite3_file* f, void* p, int n, sqlite3_int64 off) {
  return realOf(f)->pMethods->xRead(realOf(f), p, n, off);
}
int faultWrite(sqlite3_file* f, const void* p, int n, sqlite3_int64 off) {
  // Past the budget every write fails whole: what SQLite sees from a disk
  // that filled up (the bytes of a failed write are never relied on).
  if (g_armed.load() && g_budget_bytes.fetch_sub(n) < n) {
    ++g_failed;
    return g_fault_rc.load();
  }
  return realOf(f)->pMethods->xWrite(realOf(f), p, n, off);
}
int faultTruncate(sqlite3_file* f, sqlite3_int64 size) {
  return realOf(f)->pMethods->xTruncate(realOf(f), size);
}
int faultSync(sqlite3_file* f, int flags) {
  return realOf(f)->pMethods->xSync(realOf(f), flags);
}
int faultFileSize(sqlite3_file* f, sqlite3_int64* size) {
  return realOf(f)->pMethods->xFileSize(realOf(f), size);
}
int faultLock(sqlite3_file* f, int level) {
  return realOf(f)->pMethods->xLock(realOf(f), level);
}
int faultUnlock(sqlite3_file* f, int level) {
  return realOf(f)->pMethods->xUnlock(realOf(f), level);
}
int faultCheckReservedLock(sqlite3_file* f, int* out) {
  return realOf(f)->pMethods->xCheckReservedLock(realOf(f), out);
}
int faultFileControl(sqlite3_file* f, int op, void* arg) {
  return realOf(f)->pMethods->xFileControl(realOf(f), op, arg);
}
int faultSectorSize(sqlite3_file* f) {
  return realOf(f)->pMethods->xSectorSize(realOf(f));
}
int faultDeviceCharacteristics(sqlite3_file* f) {
  return realOf(f)->pMethods->xDeviceCharacteristics(realOf(f));
}
// The WAL index is shared memory (mmap), not xWrite: passed through.
int faultShmMap(sqlite3_file* f, int page, int size, int extend, void volatile** pp) {
  return realOf(f)->pMethods->xShmMap(realOf(f), page, size, extend, pp);
}
int faultShmLock(sqlite3_file* f, int offset, int n, int flags) {
  return realOf(f)->pMethods->xShmLock(realOf(f), offset, n, flags);
}
void faultShmBarrier(sqlite3_file* f) {
  realOf(f)->pMethods->xShmBarrier(realOf(f));
}
int faultShmUnmap(sqlite3_file* f, int delete_flag) {
  return realOf(f)->pMethods->xShmUnmap(realOf(f), delete_flag);
}
int faultFetch(sqlite3_file* f, sqlite3_int64 off, int n, void** pp) {
  return realOf(f)->pMethods->xFetch(realOf(f), off, n, pp);
}
int faultUnfetch(sqlite3_file* f, sqlite3_int64 off, void* p) {
  return realOf(f)->pMethods->xUnfetch(realOf(f), off, p);
}

const sqlite3_io_methods kMethods = {
    3,
    faultClose,
    faultRead,
    faultWrite,
    faultTruncate,
    faultSync,
    faultFileSize,
    faultLock,
    faultUnlock,
    faultCheckReservedLock,
    faultFileControl,
    faultSectorSize,
    faultDeviceCharacteristics,
    faultShmMap,
    faultShmLock,
    faultShmBarrier,
    faultShmUnmap,
    faultFetch,
    faultUnfetch,
};

int faultOpen(sqlite3_vfs*, const char* name, sqlite3_file* file, int flags, int* out_flags) {
  auto* ff = reinterpret_cast<FaultFile*>(file);
  ff->real = reinterpret_cast<sqlite3_file*>(ff + 1);
  const int rc = g_real->xOpen(g_real, name, ff->real, flags, out_flags);
  // SQLite calls xClose only on a file whose pMethods is set.
  ff->base.pMethods = ff->real->pMethods != nullptr ? &kMethods : nullptr;
  // Our methods forward the version 3 ones (WAL's shared memory, mmap).
  assert(ff->real->pMethods == nullptr || ff->real->pMethods->iVersion >= 3);
  return rc;
}

// Everything but opening a file is the real VFS's own.
int faultDelete(sqlite3_vfs*, const char* name, int sync_dir) {
  return g_real->xDelete(g_real, name, sync_dir);
}
int faultAccess(sqlite3_vfs*, const char* name, int flags, int* out) {
  return g_real->xAccess(g_real, name, flags, out);
}
int faultFullPathname(sqlite3_vfs*, const char* name, int n, char* out) {
  return g_real->xFullPathname(g_real, name, n, out);
}
void* faultDlOpen(sqlite3_vfs*, const char* name) {
  return g_real->xDlOpen(g_real, name);
}
void faultDlError(sqlite3_vfs*, int n, char* out) {
  g_real->xDlError(g_real, n, out);
}
void (*faultDlSym(sqlite3_vfs*, void* handle, const char* symbol))(void) {
  return g_real->xDlSym(g_real, handle, symbol);
}
void faultDlClose(sqlite3_vfs*, void* handle) {
  g_real->xDlClose(g_real, handle);
}
int faultRandomness(sqlite3_vfs*, int n, char* out) {
  return g_real->xRandomness(g_real, n, out);
}
int faultSleep(sqlite3_vfs*, int us) {
  return g_real->xSleep(g_real, us);
}
int faultCurrentTime(sqlite3_vfs*, double* out) {
  return g_real->xCurrentTime(g_real, out);
}
int faultGetLastError(sqlite3_vfs*, int n, char* out) {
  return g_real->xGetLastError(g_real, n, out);
}
int faultCurrentTimeInt64(sqlite3_vfs*, sqlite3_int64* out) {
  return g_real->xCurrentTimeInt64(g_real, out);
}

}  // namespace

void FaultVfs::install() {
  static std::once_flag once;
  std::call_once(once, [] {
    g_real = sqlite3_vfs_find(nullptr);
    assert(g_real != nullptr && g_real->iVersion >= 2);
    g_vfs.iVersion = 2;
    g_vfs.szOsFile = static_cast<int>(sizeof(FaultFile)) + g_real->szOsFile;
    g_vfs.mxPathname = g_real->mxPathname;
    g_vfs.zName = "ta-fault";
    g_vfs.xOpen = faultOpen;
    g_vfs.xDelete = faultDelete;
    g_vfs.xAccess = faultAccess;
    g_vfs.xFullPathname = faultFullPathname;
    g_vfs.xDlOpen = faultDlOpen;
    g_vfs.xDlError = faultDlError;
    g_vfs.xDlSym = faultDlSym;
    g_vfs.xDlClose = faultDlClose;
    g_vfs.xRandomness = faultRandomness;
    g_vfs.xSleep = faultSleep;
    g_vfs.xCurrentTime = faultCurrentTime;
    g_vfs.xGetLastError = faultGetLastError;
    g_vfs.xCurrentTimeInt64 = faultCurrentTimeInt64;
  });
  [[maybe_unused]] const int rc = sqlite3_vfs_register(&g_vfs, /*makeDflt=*/1);
  assert(rc == SQLITE_OK);
}

void FaultVfs::uninstall() {
  if (g_real != nullptr) sqlite3_vfs_register(g_real, /*makeDflt=*/1);
}

void FaultVfs::arm(std::size_t allowed_bytes, WriteFault fault) {
  g_fault_rc = fault == WriteFault::kDiskFull ? SQLITE_FULL : SQLITE_IOERR_WRITE;
  g_budget_bytes = static_cast<std::int64_t>(allowed_bytes);
  g_failed = 0;
  g_armed = true;
}

void FaultVfs::disarm() {
  g_armed = false;
}

std::size_t FaultVfs::failedWrites() {
  return g_failed.load();
}

}  // namespace ta::test
