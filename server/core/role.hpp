#pragma once
// Who may do what: the three roles of the station's API tokens, ordered (each may do what the
// ones below it may), and the principal a request acts as (a token's name and role). The route
// table (server/api/api.cpp) states the role each route needs; the token store
// (server/store/token_store.hpp) keeps the tokens; docs/server.md "Roles and tokens".
#include <optional>
#include <string>
#include <string_view>

namespace agv {

/// viewer: read and stream (needs no token); operator: dispatch, cancel, resume, stop-all,
/// acknowledge, saved missions; admin: scenarios, maps, zones, run deletion, tokens.
enum class Role { viewer = 0, operator_ = 1, admin = 2 };

const char* to_string(Role r);
/// "viewer", "operator", "admin"; nullopt for anything else.
std::optional<Role> parse_role(std::string_view s);
/// True when `held` may do what `needed` may.
inline bool allows(Role held, Role needed) {
  return static_cast<int>(held) >= static_cast<int>(needed);
}

/// Who a request acts as: the token's name (recorded with each operator action) and its role.
struct Principal {
  std::string name;
  Role role = Role::viewer;
};

}  // namespace agv
