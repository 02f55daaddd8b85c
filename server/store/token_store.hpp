#pragma once
// The named API tokens (migrations/0005_tokens.sql): made, listed and revoked by
// `agv-station token`, checked by the API on every request that needs a role. A token is 32
// random bytes from /dev/urandom in base64url (43 characters); the database keeps only its SHA-256
// (OpenSSL's libcrypto, which the process already loads through libmosquitto), and a presented
// token is compared with every valid token's hash in constant time. docs/server.md "Roles and
// tokens".
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "server/core/result.hpp"
#include "server/core/role.hpp"

namespace SQLite {
class Database;
}

namespace agv {

class RunStore;

/// A token as `token list` shows it: never its hash.
struct TokenRecord {
  std::string name;
  Role role = Role::viewer;
  std::int64_t created_at_ms = 0;             ///< unix ms
  std::optional<std::int64_t> revoked_at_ms;  ///< set once revoked
};

/// A token just made: its record and the token itself, shown once and never stored.
struct IssuedToken {
  TokenRecord record;
  std::string token;
};

/// 32 bytes from /dev/urandom, base64url without padding (43 characters). Problem: unavailable
/// when /dev/urandom cannot be read.
Result<std::string> generate_token();
/// The SHA-256 of `token`, 64 lower-case hex digits.
std::string token_hash(std::string_view token);
/// A token's name: 1..64 of A-Z a-z 0-9 . _ - (it appears in events, logs and alarms). Problem:
/// invalid, at the pointer "" with the reason.
Status check_token_name(std::string_view name);

class TokenStore {
 public:
  /// A connection of its own to the database of `store`, which opening it migrated. Problem:
  /// unavailable when the file cannot be opened.
  static Result<std::unique_ptr<TokenStore>> open(const RunStore& store);
  ~TokenStore();
  TokenStore(const TokenStore&) = delete;
  TokenStore& operator=(const TokenStore&) = delete;

  /// A new token named `name`. Problems: invalid (the name), conflict (the name is taken, by a
  /// valid or a revoked token), unavailable (the database or /dev/urandom failed).
  Result<IssuedToken> add(const std::string& name, Role role);
  /// Every token, valid and revoked, by name.
  Result<std::vector<TokenRecord>> list();
  /// Revokes the token `name` at once. Problems: not_found, conflict (already revoked),
  /// unavailable.
  Result<TokenRecord> revoke(const std::string& name);
  /// Who presents `token`: the valid token with its hash (nullopt: none; a revoked token is
  /// none). Every valid token's hash is compared, each in constant time. Problem: unavailable.
  Result<std::optional<Principal>> authenticate(std::string_view token);

 private:
  explicit TokenStore(std::unique_ptr<SQLite::Database> db);
  std::mutex mutex_;  // one call at a time on the connection
  std::unique_ptr<SQLite::Database> db_;
};

}  // namespace agv
