#pragma once
// Disk damage on the test's backend (fixtures.hpp's atlasWhere): one byte of
// a stored blob flipped in place, its checksum left as it was. SQLite's are
// fixtures.hpp's raw writes; on PostgreSQL the same row is updated with the
// checksum triggers off (session_replication_role, the throwaway cluster's
// superuser), as they would otherwise mend the damage.

#include <catch2/catch.hpp>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "database.hpp"
#include "fixtures.hpp"

namespace ta::test {

namespace detail {

// Flips byte `offset` of `column` in the rows of `table` matched by `match`.
inline void flipPgByte(const std::string& path, std::string_view table, std::string_view column,
                       const std::string& match, int offset) {
  auto db = storage::Database::open(atlasWhere(path), storage::Database::Mode::kReadWrite);
  REQUIRE(db.ok());
  const std::string col(column), at = std::to_string(offset);
  const std::string sql = "SET session_replication_role = replica; UPDATE " + std::string(table) +
                          " SET " + col + " = set_byte(" + col + ", " + at + ", get_byte(" + col +
                          ", " + at + ") # 90) WHERE " + match + "; RESET session_replication_role";
  const auto done = (*db)->exec(sql, "damage");
  INFO((done.ok() ? std::string() : done.error().message()));
  REQUIRE(done.ok());
}

}  // namespace detail

// flipBlobByte on the test's backend: `rowid` is SQLite's rowid, on
// PostgreSQL the row's key (the submap's id for its mesh and height grid,
// the scan's row for its points, else the table's id).
inline void damageBlob(const std::string& path, const char* table, const char* column,
                       std::int64_t rowid, int offset) {
  if (!onPostgres()) return flipBlobByte(path, table, column, rowid, offset);
  const std::string_view t(table);
  const char* key = t == "submap_meshes" || t == "submap_heights" ? "submap_id"
                    : t == "scan_points"                          ? "scan_row"
                                                                  : "id";
  detail::flipPgByte(path, t, column, std::string(key) + " = " + std::to_string(rowid), offset);
}

// flipBlobByte on the test's backend for the one row of `table` that
// `match` (an SQL condition both dialects read alike) selects.
inline void damageBlobWhere(const std::string& path, const char* table, const char* column,
                            const std::string& match, int offset) {
  if (onPostgres()) return detail::flipPgByte(path, table, column, match, offset);
  const std::int64_t rowid =
      rawCount(path, "SELECT rowid FROM " + std::string(table) + " WHERE " + match);
  REQUIRE(rowid > 0);
  flipBlobByte(path, table, column, rowid, offset);
}

// flipDemTileByte on the test's backend.
inline void damageDemTile(const std::string& path, std::int64_t col0, std::int64_t row0,
                          int offset) {
  if (!onPostgres()) return flipDemTileByte(path, col0, row0, offset);
  detail::flipPgByte(path, "dem_tiles", "heights",
                     "col0 = " + std::to_string(col0) + " AND row0 = " + std::to_string(row0),
                     offset);
}

// rawExec on the test's backend: `sql`, in words both dialects read alike,
// on a connection of its own, as an older build or an operator would leave
// the atlas (triggers fire, as they do on SQLite).
inline void tamper(const std::string& path, const std::string& sql) {
  if (!onPostgres()) return rawExec(path, sql);
  auto db = storage::Database::open(atlasWhere(path), storage::Database::Mode::kReadWrite);
  REQUIRE(db.ok());
  const auto done = (*db)->exec(sql, "tamper");
  INFO((done.ok() ? std::string() : done.error().message()));
  REQUIRE(done.ok());
}

// The first `columns` columns, as integers, of the first row of `sql` on the
// test's backend, on a connection of its own; empty without a row.
inline std::vector<std::int64_t> rawRow(const std::string& path, const std::string& sql,
                                        int columns) {
  auto db = storage::Database::open(atlasWhere(path), storage::Database::Mode::kReadOnly);
  REQUIRE(db.ok());
  auto st = (*db)->prepare(sql);
  REQUIRE(st.ok());
  auto row = (*st)->step();
  REQUIRE(row.ok());
  std::vector<std::int64_t> out;
  if (*row) {
    for (int c = 0; c < columns; ++c) out.push_back((*st)->columnInt(c));
  }
  return out;
}

}  // namespace ta::test
