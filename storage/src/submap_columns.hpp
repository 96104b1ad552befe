#pragma once
// The box and statistics columns of a submaps row (schema/0003_submaps.sql),
// declared once: storeSubmap's INSERT, the UPDATEs of a pose change and of a
// compaction rewrite, and submapFromRow's SELECT all take their column names,
// binding order and reading from here. Private to storage.

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "database.hpp"
#include "ta/meshing/statistics.hpp"
#include "ta/storage/records.hpp"

namespace ta::storage {

// Binds consecutive parameters of `st` from `first`, counting for the caller.
class Binder {
 public:
  explicit Binder(Statement& st, int first = 1) : st_(st), i_(first) {}
  Binder& operator()(double v) { return st_.bind(i_++, v), *this; }
  Binder& operator()(std::int64_t v) { return st_.bind(i_++, v), *this; }
  Binder& operator()(std::size_t v) { return st_.bind(i_++, static_cast<std::int64_t>(v)), *this; }
  Binder& operator()(int v) { return st_.bind(i_++, std::int64_t{v}), *this; }
  Binder& operator()(std::string_view v) { return st_.bind(i_++, v), *this; }
  Binder& blob(std::string_view v) { return st_.bindBlob(i_++, v), *this; }
  Binder& null() { return st_.bindNull(i_++), *this; }
  int next() const { return i_; }

 private:
  Statement& st_;
  int i_;
};

// One column of ScanStatistics: its SQL name (the C++ field's spelling), how
// a value binds to it and how it is read back into a ScanStatistics.
struct StatisticsColumn {
  const char* name;
  void (*bind)(Binder& b, const meshing::ScanStatistics& s);
  void (*read)(const Statement& st, int column, meshing::ScanStatistics& s);
};

// The statistics columns in their one order: the scalars of DESIGN.md's
// table, then the slope histograms (bin width, decimated and full-resolution
// counts and area fractions as little-endian blobs).
extern const std::array<StatisticsColumn, 17> kStatisticsColumns;

// The box columns (min_x_m ... max_z_m) then kStatisticsColumns: their
// count, their names joined by ", " each after `prefix` ("s."), and the
// "name = ?" list of an UPDATE.
inline constexpr int kBoxAndStatisticsColumnCount = 6 + static_cast<int>(kStatisticsColumns.size());
std::string boxAndStatisticsColumns(std::string_view prefix = "");
std::string boxAndStatisticsSet();

// Binds box and statistics in the order of boxAndStatisticsColumns; reads
// them back from the result columns first..first + kBoxAndStatisticsColumnCount - 1.
// Reading sets both histograms' bin_deg from the one slope_bin_deg column.
void bindBoxAndStatistics(Binder& b, const Box3& box, const meshing::ScanStatistics& s);
void readBoxAndStatistics(const Statement& st, int first, Box3& box, meshing::ScanStatistics& s);

}  // namespace ta::storage
