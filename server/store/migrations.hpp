#pragma once
// The database migrations compiled into the binary (migrations/NNNN_name.sql, embedded at build
// time by server/store/migrations_embed.cmake).
#include <span>
#include <string_view>

namespace agv {

struct Migration {
  int number = 0;         ///< NNNN of the file name; the schema version once applied
  std::string_view name;  ///< file name, e.g. "0001_init.sql"
  std::string_view sql;   ///< the file's contents, run as one script
};

/// All migrations found in migrations/ at build time, ascending by number, numbered 1..N.
std::span<const Migration> embedded_migrations();

}  // namespace agv
