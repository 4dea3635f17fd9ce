// The schema migrations compiled into libmap from schema/NNN_*.sql (see cmake/EmbedSql.cmake).
// Internal to the store module.
#pragma once

#include <vector>

namespace vmap::internal {

struct Migration {
  int version;       // the user_version a file has after this migration
  const char* file;  // e.g. "001_initial.sql"
  const char* sql;
};

// Ordered by version: 1, 2, 3, ...
const std::vector<Migration>& Migrations();

}  // namespace vmap::internal
