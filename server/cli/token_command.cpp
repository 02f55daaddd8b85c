// `agv-station token add --role R --name N`, `token list`, `token revoke --name N` (all with
// [--db FILE]).
#include "server/cli/token_command.hpp"

#include <filesystem>
#include <iomanip>
#include <ostream>

#include "server/core/file_paths.hpp"
#include "server/store/run_store.hpp"
#include "server/store/token_store.hpp"
#include "server/vda5050/topics.hpp"

namespace agv {

namespace {

constexpr const char* kPrefix = "agv-station token: ";

// A problem as an exit code: the store failing is 1, everything else is the input's (2).
int report(const Problem& p, std::ostream& err) {
  err << kPrefix << p.detail << "\n";
  return p.kind == Problem::Kind::unavailable || p.kind == Problem::Kind::internal ? 1 : 2;
}

// The database the command works on; `add` may create it (or fill an empty file), the others
// need an existing one. A file that is not SQLite's is never opened (opening a store migrates,
// so writes, it).
Result<std::unique_ptr<TokenStore>> open_tokens(const TokenCommandOptions& o,
                                                std::unique_ptr<RunStore>& store) {
  auto bad = [](std::string d) { return Problem::of(Problem::Kind::bad_request, std::move(d)); };
  std::error_code ec;
  const bool exists = std::filesystem::exists(o.db_path, ec);
  if (!exists && o.action != TokenCommandOptions::Action::add)
    return bad("--db " + o.db_path + ": no database there");
  if (exists) {
    if (Status readable = check_input_file(o.db_path); !readable)
      return bad("--db " + readable.problem().detail);
    const bool empty = std::filesystem::file_size(o.db_path, ec) == 0;
    if (!(empty && o.action == TokenCommandOptions::Action::add) && !is_sqlite_file(o.db_path))
      return bad("--db " + o.db_path + " is not a station database");
  }
  std::string error;
  store = RunStore::open(o.db_path, &error);
  if (!store) return bad("--db " + o.db_path + ": " + error);
  return TokenStore::open(*store);
}

std::string when(const std::optional<std::int64_t>& ms) {
  return ms ? vda5050::iso8601_utc(*ms) : "-";
}

void print_list(const std::vector<TokenRecord>& tokens, std::ostream& out) {
  out << std::left << std::setw(24) << "NAME" << std::setw(10) << "ROLE" << std::setw(26)
      << "CREATED"
      << "REVOKED\n";
  for (const TokenRecord& t : tokens)
    out << std::setw(24) << t.name << std::setw(10) << to_string(t.role) << std::setw(26)
        << when(t.created_at_ms) << when(t.revoked_at_ms) << "\n";
}

}  // namespace

int run_token(const TokenCommandOptions& o, std::ostream& out, std::ostream& err) {
  using Action = TokenCommandOptions::Action;
  std::optional<Role> role;
  if (o.action == Action::add && !(role = parse_role(o.role))) {
    err << kPrefix << "--role must be viewer, operator or admin, got \"" << o.role << "\"\n";
    return 2;
  }
  if (o.action != Action::list)
    if (Status named = check_token_name(o.name); !named) {
      err << kPrefix << "--name: " << named.problem().detail << "\n";
      return 2;
    }
  std::unique_ptr<RunStore> store;
  Result<std::unique_ptr<TokenStore>> tokens = open_tokens(o, store);
  if (!tokens) return report(tokens.problem(), err);
  switch (o.action) {
    case Action::add: {
      Result<IssuedToken> issued = (*tokens)->add(o.name, *role);
      if (!issued) return report(issued.problem(), err);
      out << issued->token << "\n";
      err << kPrefix << "made the " << to_string(*role) << " token " << o.name
          << " (shown once: only its SHA-256 is stored)\n";
      return 0;
    }
    case Action::list: {
      Result<std::vector<TokenRecord>> all = (*tokens)->list();
      if (!all) return report(all.problem(), err);
      print_list(*all, out);
      return 0;
    }
    case Action::revoke: {
      Result<TokenRecord> revoked = (*tokens)->revoke(o.name);
      if (!revoked) return report(revoked.problem(), err);
      err << kPrefix << "revoked " << o.name << " (" << to_string(revoked->role)
          << "); a running station refuses it from its next request\n";
      return 0;
    }
  }
  return 0;
}

}  // namespace agv
