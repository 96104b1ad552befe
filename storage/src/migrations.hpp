#pragma once
// Schema migrations embedded from schema/*.sql at build time.

#include <vector>

namespace ta::storage {

struct Migration {
  int version;       // NNNN of the file name; applied in order, each once
  const char* name;  // file name, for messages
  const char* sql;
};

const std::vector<Migration>& migrations();

}  // namespace ta::storage
