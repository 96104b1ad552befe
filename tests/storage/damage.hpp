#pragma once
// Raw access to an atlas on the test's backend (fixtures.hpp's atlasWhere),
// for the cases that damage it or leave it as an older build did: a byte
// flipped in place with its checksum left as it was, a statement run, a row
// read back. SQLite's are fixtures.hpp's raw writes; on PostgreSQL damage is
// an UPDATE with the triggers off (session_replication_role, as the
// throwaway cluster's superuser), since the checksum triggers would mend it.

#include <sqlite3.h>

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

// The column PostgreSQL keys `table`'s rows by where SQLite has a rowid:
// the submap's id for its mesh and height grid, the scan's row for its
// points, a model's version, else the table's id.
inline std::string pgKey(std::string_view table) {
  if (table == "submap_meshes" || table == "submap_heights") return "submap_id";
  if (table == "scan_points") return "scan_row";
  if (table == "class_models") return "version";
  return "id";
}

}  // namespace detail

// flipBlobByte on the test's backend: `rowid` is SQLite's rowid, on
// PostgreSQL the row's key (detail::pgKey).
inline void damageBlob(const std::string& path, const char* table, const char* column,
                       std::int64_t rowid, int offset) {
  if (!onPostgres()) return flipBlobByte(path, table, column, rowid, offset);
  detail::flipPgByte(path, table, column, detail::pgKey(table) + " = " + std::to_string(rowid),
                     offset);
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

// One character of a text column changed in place to `to` (its checksum
// left as it was), in the row of `table` whose rowid (on PostgreSQL its
// key, detail::pgKey) is `id`:
// damage that still parses where a flipped byte would not.
inline void damageChar(const std::string& path, const char* table, const char* column,
                       std::int64_t id, int offset, char to) {
  if (onPostgres()) {
    auto db = storage::Database::open(atlasWhere(path), storage::Database::Mode::kReadWrite);
    REQUIRE(db.ok());
    const std::string col(column);
    const auto done = (*db)->exec(
        "SET session_replication_role = replica; UPDATE " + std::string(table) + " SET " + col +
            " = overlay(" + col + " placing '" + std::string(1, to) + "' from " +
            std::to_string(offset + 1) + " for 1) WHERE " + detail::pgKey(table) + " = " +
            std::to_string(id) + "; RESET session_replication_role",
        "damage");
    INFO((done.ok() ? std::string() : done.error().message()));
    REQUIRE(done.ok());
    return;
  }
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_blob* blob = nullptr;
  REQUIRE(sqlite3_blob_open(db, "main", table, column, id, 1, &blob) == SQLITE_OK);
  REQUIRE(sqlite3_blob_write(blob, &to, 1, offset) == SQLITE_OK);
  sqlite3_blob_close(blob);
  sqlite3_close(db);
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
