// The named API tokens (token_store.hpp): the random token, its SHA-256, and the tokens table.
#include "server/store/token_store.hpp"

#include <fcntl.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <array>
#include <stdexcept>

#include "server/core/base64.hpp"
#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

using namespace store_detail;

namespace {

constexpr std::size_t kTokenBytes = 32;
constexpr const char* kSelectTokens = "SELECT name, role, created_at_ms, revoked_at_ms FROM tokens";

Problem unavailable(const std::string& what) {
  return Problem::of(Problem::Kind::unavailable, "token store: " + what);
}

TokenRecord read_token(const SQLite::Statement& st) {
  // The CHECK constraint keeps the role one of the three.
  return {st.getColumn(0).getString(),
          parse_role(st.getColumn(1).getString()).value_or(Role::viewer),
          st.getColumn(2).getInt64(), opt_int64(st, 3)};
}

// Runs `body` on the connection, a database exception becoming an unavailable problem.
template <class T, class F>
Result<T> on_db(std::mutex& m, const char* what, F&& body) {
  try {
    std::lock_guard lock(m);
    return body();
  } catch (const SQLite::Exception& e) {
    return unavailable(std::string(what) + ": " + describe(e));
  } catch (const std::exception& e) {
    return unavailable(std::string(what) + ": " + e.what());
  }
}

}  // namespace

Result<std::string> generate_token() {
  std::array<char, kTokenBytes> bytes{};
  const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return unavailable("cannot open /dev/urandom");
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (got != bytes.size()) return unavailable("cannot read /dev/urandom");
  return base64url_encode(std::string_view(bytes.data(), bytes.size()));
}

std::string token_hash(std::string_view token) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> md{};
  unsigned int len = 0;
  if (EVP_Digest(token.data(), token.size(), md.data(), &len, EVP_sha256(), nullptr) != 1 ||
      len != 32)
    throw std::runtime_error("SHA-256 failed (OpenSSL EVP_Digest)");  // a broken libcrypto
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < len; ++i) {
    out.push_back(kHex[md[i] >> 4]);
    out.push_back(kHex[md[i] & 15U]);
  }
  return out;
}

Status check_token_name(std::string_view name) {
  auto bad = [](std::string detail) {
    return Problem::of(Problem::Kind::invalid, detail, {{"", detail}});
  };
  if (name.empty() || name.size() > 64) return bad("a token's name is 1..64 characters");
  for (const char c : name)
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
          c == '_' || c == '-'))
      return bad("a token's name may hold only A-Z a-z 0-9 . _ - (got \"" + std::string(name) +
                 "\")");
  return Ok{};
}

Result<std::unique_ptr<TokenStore>> TokenStore::open(const RunStore& store) {
  try {
    return std::unique_ptr<TokenStore>(
        new TokenStore(open_connection(store.path(), SQLite::OPEN_READWRITE, 5000)));
  } catch (const std::exception& e) {
    return unavailable("cannot open " + store.path() + ": " + e.what());
  }
}

TokenStore::TokenStore(std::unique_ptr<SQLite::Database> db) : db_(std::move(db)) {}
TokenStore::~TokenStore() = default;

Result<IssuedToken> TokenStore::add(const std::string& name, Role role) {
  if (Status ok = check_token_name(name); !ok) return std::move(ok).take_problem();
  Result<std::string> token = generate_token();
  if (!token) return std::move(token).take_problem();
  return on_db<IssuedToken>(mutex_, "add", [&]() -> Result<IssuedToken> {
    if (auto old =
            select_one(*db_, std::string(kSelectTokens) + " WHERE name = ?", name, read_token))
      return Problem::of(Problem::Kind::conflict,
                         "a token named " + name + " exists already" +
                             (old->revoked_at_ms ? " (revoked; names are never reused)" : "") +
                             "; choose another name");
    const TokenRecord rec{name, role, wall_ms(), std::nullopt};
    exec(*db_, "INSERT INTO tokens (name, role, hash, created_at_ms) VALUES (?, ?, ?, ?)", name,
         to_string(role), token_hash(*token), rec.created_at_ms);
    return IssuedToken{rec, std::move(*token)};
  });
}

Result<std::vector<TokenRecord>> TokenStore::list() {
  return on_db<std::vector<TokenRecord>>(mutex_, "list", [&] {
    return select_all(*db_, std::string(kSelectTokens) + " ORDER BY name", read_token);
  });
}

Result<TokenRecord> TokenStore::revoke(const std::string& name) {
  return on_db<TokenRecord>(mutex_, "revoke", [&]() -> Result<TokenRecord> {
    auto rec = select_one(*db_, std::string(kSelectTokens) + " WHERE name = ?", name, read_token);
    if (!rec) return Problem::of(Problem::Kind::not_found, "no token named " + name);
    if (rec->revoked_at_ms)
      return Problem::of(Problem::Kind::conflict, "the token " + name + " is already revoked");
    rec->revoked_at_ms = wall_ms();
    exec(*db_, "UPDATE tokens SET revoked_at_ms = ? WHERE name = ?", *rec->revoked_at_ms, name);
    return *rec;
  });
}

Result<std::optional<Principal>> TokenStore::authenticate(std::string_view token) {
  const std::string hash = token_hash(token);
  return on_db<std::optional<Principal>>(mutex_, "authenticate", [&] {
    SQLite::Statement st(*db_, "SELECT name, role, hash FROM tokens WHERE revoked_at_ms IS NULL");
    std::optional<Principal> who;
    while (st.executeStep()) {
      const std::string stored = st.getColumn(2).getString();
      // No early exit: every valid token is compared, each over its whole length.
      if (stored.size() == hash.size() &&
          CRYPTO_memcmp(stored.data(), hash.data(), hash.size()) == 0)
        who = Principal{st.getColumn(0).getString(),
                        parse_role(st.getColumn(1).getString()).value_or(Role::viewer)};
    }
    return who;
  });
}

}  // namespace agv
