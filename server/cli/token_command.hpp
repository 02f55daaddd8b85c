#pragma once
// `agv-station token add|list|revoke`: the named API tokens of a station's database
// (server/store/token_store.hpp; docs/server.md "Roles and tokens").
#include <iosfwd>
#include <string>

namespace agv {

struct TokenCommandOptions {
  enum class Action { add, list, revoke };
  Action action = Action::list;
  std::string db_path = "agv-station.db";  ///< `add` creates it when missing; the others need it
  std::string name;                        ///< add, revoke
  std::string role;                        ///< add: viewer | operator | admin
};

/// 0: done (`add` prints the token alone on `out`, once; `list` a table); 2: bad input (a name or
/// role that is not one, a name taken, no such token, already revoked, no station database at
/// db_path); 1: the database failed. Messages go to `err`, one line each.
int run_token(const TokenCommandOptions& options, std::ostream& out, std::ostream& err);

}  // namespace agv
