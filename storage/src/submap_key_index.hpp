#pragma once
// The keys of every submap in memory, with what region queries filter on,
// for a SQLite atlas's region queries (Atlas::querySubmapKeys): a uniform
// grid over their W boxes answers a 20 m box in a few thousand instructions
// where the R*Tree and the row reads took some 150,000. It is a copy of the
// database, never a source: it stands while no connection, of this process
// or another, has committed since it was read (SQLite's data_version), or
// none of the commits since changed a submap (schema/0016's count). Private
// to storage.

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "database.hpp"
#include "ta/storage/records.hpp"

namespace ta::storage {

// The z range a region query's box asks for, an open side as +-1e300 (the
// R*Tree compares with it as with any number); none when both sides are
// open (a 2D box). The region statement (submaps.cpp) and the index both
// follow it.
inline std::optional<std::pair<double, double>> regionZRange(const Box3& box) {
  const bool low = std::isfinite(box.min_m.z()), high = std::isfinite(box.max_m.z());
  if (!low && !high) return std::nullopt;
  return std::pair(low ? box.min_m.z() : -1e300, high ? box.max_m.z() : 1e300);
}

class SubmapKeyIndex {
 public:
  // Every row of `db`'s submaps table, read in one statement (one snapshot).
  static Result<SubmapKeyIndex> read(Database& db);

  // What the region statement (submaps.cpp) answers for `q`, limit and box
  // already checked: the same keys in the same order, the same cursor.
  SubmapKeyPage query(const RegionQuery& q) const;

  std::size_t size() const { return entries_.size(); }

 private:
  static constexpr std::uint8_t kNoClass = 0xff;
  struct Entry {
    SubmapKey key;
    std::int64_t captured_at_ms = 0;
    double min[3] = {}, max[3] = {};
    std::uint32_t rover = 0;  // into rovers_
    std::uint8_t terrain_class = kNoClass;
  };
  // The cells columns c0..c1, rows r0..r1 (clamped to the grid).
  struct Cells {
    std::size_t c0 = 0, c1 = 0, r0 = 0, r1 = 0;
    std::size_t count() const { return (c1 - c0 + 1) * (r1 - r0 + 1); }
  };
  // The cells an xy box [min, max] meets.
  Cells cellsOf(const double* min, const double* max) const;
  bool passes(const Entry& e, const RegionQuery& q, std::optional<std::uint32_t> rover) const;
  void buildGrid();

  std::vector<Entry> entries_;  // ascending id
  std::vector<std::string> rovers_;
  // The grid: cell (c, r) covers x in [x0 + c cell, x0 + (c + 1) cell), the
  // same in y; it lists the entries whose box meets it, ascending. Entries
  // that would meet more than kMaxCellsAnEntry cells are in `wide_` instead,
  // tried by every query.
  double x0_ = 0, y0_ = 0, cell_ = 1;
  std::size_t cols_ = 0, rows_ = 0;
  std::vector<std::uint32_t> cell_start_;  // cols_ * rows_ + 1 offsets into cell_entries_
  std::vector<std::uint32_t> cell_entries_;
  std::vector<std::uint32_t> wide_;
};

// An atlas's SubmapKeyIndex and when it holds (Atlas::Impl). One dedicated
// connection asks SQLite's `PRAGMA data_version`, which changes whenever
// another connection commits to the file; after a new value, the count of
// submap changes (schema/0016) says whether to read the index again.
class SubmapKeyIndexCache {
 public:
  explicit SubmapKeyIndexCache(std::string path) : path_(std::move(path)) {}

  // The index as the database holds it now, or null while it is being read
  // again (by another thread, or after a read too recent: the caller asks
  // the database itself then).
  Result<std::shared_ptr<const SubmapKeyIndex>> current();
  // Times current() read the index from the database.
  std::uint64_t reads() const { return reads_; }

 private:
  using Clock = std::chrono::steady_clock;
  std::string path_;
  std::mutex mu_;
  std::unique_ptr<Database> watch_;  // under mu_, or the reading thread's
  std::shared_ptr<const SubmapKeyIndex> index_;
  std::int64_t index_data_version_ = 0;
  std::optional<std::int64_t> index_changes_;  // none: no count to trust
  bool reading_ = false;
  // Reading the index again waits for this: at most about a fifth of a core
  // goes to reading while submaps keep coming.
  Clock::time_point next_read_{};
  std::atomic<std::uint64_t> reads_{0};
};

}  // namespace ta::storage
