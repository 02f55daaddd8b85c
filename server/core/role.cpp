// The role names (server/core/role.hpp).
#include "server/core/role.hpp"

namespace agv {

const char* to_string(Role r) {
  switch (r) {
    case Role::viewer:
      return "viewer";
    case Role::operator_:
      return "operator";
    case Role::admin:
      break;
  }
  return "admin";
}

std::optional<Role> parse_role(std::string_view s) {
  for (Role r : {Role::viewer, Role::operator_, Role::admin})
    if (s == to_string(r)) return r;
  return std::nullopt;
}

}  // namespace agv
