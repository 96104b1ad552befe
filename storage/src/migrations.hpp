#pragma once
// Schema migrations embedded at build time: the atlas's from schema/*.sql,
// the push outbox's (outbox.hpp) from schema/outbox/*.sql, and the atlas's
// PostgreSQL twins (pg_schema.hpp) from schema/pg/*.sql.

#include <vector>

namespace ta::storage {

struct Migration {
  int version;       // NNNN of the file name; applied in order, each once
  const char* name;  // file name, for messages
  const char* sql;
};

const std::vector<Migration>& migrations();
const std::vector<Migration>& outboxMigrations();
const std::vector<Migration>& pgMigrations();

}  // namespace ta::storage
