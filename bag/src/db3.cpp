// rosbag2's sqlite3 storage, read from memory (sqlite3_deserialize) so that
// a .db3 compressed whole reads the same way as a plain one and nothing is
// ever written beside the bag.

#include <sqlite3.h>

#include <map>
#include <memory>

#include "decompress.hpp"
#include "ta/bag/bag_files.hpp"

namespace ta::bag {
namespace {

struct DbCloser {
  void operator()(sqlite3* db) const { sqlite3_close(db); }
};
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const { sqlite3_finalize(s); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

std::string text(sqlite3_stmt* s, int col) {
  const unsigned char* t = sqlite3_column_text(s, col);
  return t ? std::string(reinterpret_cast<const char*>(t),
                         static_cast<std::size_t>(sqlite3_column_bytes(s, col)))
           : std::string();
}

struct Topic {
  std::string name, type, format;
};

}  // namespace

Status readDb3(std::string bytes, const std::string& file, const TopicFilter& wanted,
               const MessageVisitor& visit) {
  if (bytes.size() < 100 || bytes.compare(0, 16, std::string("SQLite format 3\0", 16)) != 0)
    return Error::invalid(file, "not an SQLite database (no header)");
  // A bag recorded in WAL mode: read as a rollback-journal database (the
  // in-memory copy has no -wal file beside it).
  if (bytes[18] == 2) bytes[18] = 1;
  if (bytes[19] == 2) bytes[19] = 1;
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(":memory:", &raw, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(raw);
    return Error::internal(file, "SQLite could not open a memory database");
  }
  Db db(raw);
  const int rc =
      sqlite3_deserialize(db.get(), "main", reinterpret_cast<unsigned char*>(bytes.data()),
                          static_cast<sqlite3_int64>(bytes.size()),
                          static_cast<sqlite3_int64>(bytes.size()), SQLITE_DESERIALIZE_READONLY);
  if (rc != SQLITE_OK)
    return Error::invalid(file, std::string("SQLite: ") + sqlite3_errmsg(db.get()));

  auto prepare = [&](const char* sql) -> Result<Stmt> {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db.get(), sql, -1, &s, nullptr) != SQLITE_OK) {
      sqlite3_finalize(s);
      return Error::invalid(file,
                            std::string("not a rosbag2 database: ") + sqlite3_errmsg(db.get()));
    }
    return Stmt(s);
  };
  std::map<sqlite3_int64, Topic> topics;
  {
    TA_ASSIGN_OR_RETURN(Stmt s, prepare("SELECT id, name, type, serialization_format FROM topics"));
    int step;
    while ((step = sqlite3_step(s.get())) == SQLITE_ROW) {
      topics[sqlite3_column_int64(s.get(), 0)] = {text(s.get(), 1), text(s.get(), 2),
                                                  text(s.get(), 3)};
    }
    if (step != SQLITE_DONE)
      return Error::corrupt(file + ": topics", std::string("SQLite: ") + sqlite3_errmsg(db.get()));
  }
  std::string ids;
  for (const auto& [id, topic] : topics) {
    if (!wanted(topic.name)) continue;
    ids += (ids.empty() ? "" : ",") + std::to_string(id);
  }
  if (ids.empty()) return {};
  const std::string sql = "SELECT id, topic_id, timestamp, data FROM messages WHERE topic_id IN (" +
                          ids + ") ORDER BY timestamp, id";
  TA_ASSIGN_OR_RETURN(Stmt s, prepare(sql.c_str()));
  int step;
  while ((step = sqlite3_step(s.get())) == SQLITE_ROW) {
    const sqlite3_int64 row = sqlite3_column_int64(s.get(), 0);
    const std::string where = file + ": row " + std::to_string(row);
    const Topic& topic = topics.at(sqlite3_column_int64(s.get(), 1));
    if (sqlite3_column_type(s.get(), 3) != SQLITE_BLOB &&
        sqlite3_column_type(s.get(), 3) != SQLITE_NULL)
      return Error::corrupt(where, "messages.data is not a blob");
    const void* blob = sqlite3_column_blob(s.get(), 3);
    std::string_view data(static_cast<const char*>(blob),
                          blob ? static_cast<std::size_t>(sqlite3_column_bytes(s.get(), 3)) : 0);
    std::string inflated;
    // compression_mode message: each blob a zstd frame (CDR never starts so).
    if (isZstd(data)) {
      TA_ASSIGN_OR_RETURN(inflated, zstdDecompress(data, kMaxBagFileBytes, where));
      data = inflated;
    }
    BagMessage m;
    m.topic = topic.name;
    m.type = topic.type;
    m.encoding = topic.format;
    m.log_time_ns = sqlite3_column_int64(s.get(), 2);
    m.data = data;
    m.where = where;
    TA_RETURN_IF_ERROR(visit(m));
  }
  if (step != SQLITE_DONE)
    return Error::corrupt(file + ": messages", std::string("SQLite: ") + sqlite3_errmsg(db.get()));
  return {};
}

}  // namespace ta::bag
