// Who a request acts as: the token store the API opens beside the run store, the check of a
// bearer token (the station's own token, else a named one), and GET /whoami, which tells the
// dashboard the role its token holds.
#include "server/api/handlers.hpp"
#include "server/store/run_store.hpp"
#include "server/store/token_store.hpp"

namespace agv::api {

void ApiServices::open_tokens() {
  Result<std::unique_ptr<TokenStore>> opened = TokenStore::open(store);
  if (opened)
    tokens = std::move(*opened);
  else
    tokens_error = opened.problem().detail;
}

Result<std::optional<Principal>> authenticate(const ApiServices& api, std::string_view token) {
  if (token.empty()) return std::optional<Principal>();
  if (!api.options.token.empty() && constant_time_equal(token, api.options.token))
    return std::optional<Principal>(Principal{api.options.token_name, Role::admin});
  if (!api.tokens) return Problem::of(Problem::Kind::unavailable, api.tokens_error);
  return api.tokens->authenticate(token);
}

// No token: anonymous, a viewer. A token: its name and role, or 401 when it is wrong or revoked
// (so that the dashboard can tell a stale token from none).
ApiResponse get_whoami(const ApiServices& api, const RequestContext& request) {
  const std::optional<std::string> token = bearer_token(request.request);
  if (!token)
    return json_response(200, {{"name", nullptr}, {"role", "viewer"}, {"authenticated", false}});
  Result<std::optional<Principal>> who = authenticate(api, *token);
  if (!who) return respond(who.problem());
  if (!*who) return unauthorized(false, Role::viewer);
  return json_response(
      200, {{"name", (*who)->name}, {"role", to_string((*who)->role)}, {"authenticated", true}});
}

}  // namespace agv::api
