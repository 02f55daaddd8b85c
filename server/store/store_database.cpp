// The store's database: connection setup (the pragmas every connection gets), the forward-only
// migrations, RunStore's opening and error reporting, ids, and the column readers the other
// store files share.
#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <random>
#include <utility>

#include "server/core/clock.hpp"
#include "server/store/run_store.hpp"
#include "server/store/store_detail.hpp"

namespace agv {

namespace store_detail {

void default_log(const std::string& line) {
  std::fprintf(stderr, "agv-station: %s\n", line.c_str());
}

std::string describe(const SQLite::Exception& e) {
  return std::string(e.what()) + " (sqlite error " + std::to_string(e.getExtendedErrorCode()) + ")";
}

namespace {

// Every connection gets the same settings: WAL (readers never block the writer), synchronous
// NORMAL (in WAL mode a crash may lose the last commits but never corrupts), foreign keys (for
// the ON DELETE CASCADE from runs) and a busy timeout (the two connections wait for each other
// instead of failing with SQLITE_BUSY).
void configure_connection(SQLite::Database& db, int busy_timeout_ms) {
  db.setBusyTimeout(busy_timeout_ms);
  const std::string mode = db.execAndGet("PRAGMA journal_mode = WAL").getString();
  if (mode != "wal") {
    throw SQLite::Exception("journal_mode is '" + mode + "', not 'wal' (in-memory database?)");
  }
  db.exec("PRAGMA synchronous = NORMAL");
  db.exec("PRAGMA foreign_keys = ON");
}

// Forward-only migrations: everything above the file's user_version is applied in ONE
// transaction that also sets user_version, so a failure leaves the file as it was.
bool migrate(SQLite::Database& db, std::span<const Migration> migrations, std::string* error) {
  for (std::size_t i = 0; i < migrations.size(); ++i) {
    if (migrations[i].number != static_cast<int>(i) + 1) {
      *error =
          "migration list is not numbered 1, 2, 3, ... (" + std::string(migrations[i].name) + ")";
      return false;
    }
  }
  const int known = migrations.empty() ? 0 : migrations.back().number;
  auto too_new = [&](int version) {
    *error = "database schema version " + std::to_string(version) +
             " is newer than this agv-station (knows up to " + std::to_string(known) +
             "); upgrade agv-station";
  };
  int version = user_version(db);
  if (version > known) {
    too_new(version);
    return false;
  }
  if (version == known) return true;

  // IMMEDIATE: take the write lock first, then re-read, so two processes cannot both migrate.
  SQLite::Transaction txn(db, SQLite::TransactionBehavior::IMMEDIATE);
  version = user_version(db);
  if (version > known) {
    too_new(version);
    return false;
  }
  for (const Migration& m : migrations) {
    if (m.number <= version) continue;
    try {
      db.exec(std::string(m.sql));
    } catch (const SQLite::Exception& e) {
      *error = "migration " + std::string(m.name) + " failed: " + describe(e);
      return false;  // ~Transaction rolls everything back
    }
    if (sqlite3_get_autocommit(db.getHandle()) != 0) {
      *error = "migration " + std::string(m.name) +
               " ended the migration transaction (no BEGIN/COMMIT in migration files)";
      return false;
    }
  }
  db.exec("PRAGMA user_version = " + std::to_string(known));
  txn.commit();
  return true;
}

// The database will hold the hashes of the API tokens: only its owner may read it, whatever the
// umask. The file is created (or narrowed) to 0600 before SQLite opens it; SQLite gives the -wal
// and -shm files the mode of the database file, and any left from an earlier run are narrowed too.
void restrict_to_owner(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, S_IRUSR | S_IWUSR);
  if (fd < 0) return;  // a missing folder or a directory: SQLite's open reports it
  ::fchmod(fd, S_IRUSR | S_IWUSR);
  ::close(fd);
  for (const char* suffix : {"-wal", "-shm", "-journal"})
    ::chmod((path + suffix).c_str(), S_IRUSR | S_IWUSR);  // ENOENT when absent: nothing to do
}

}  // namespace

std::unique_ptr<SQLite::Database> open_connection(const std::string& path, int flags,
                                                  int busy_timeout_ms) {
  if (flags & SQLite::OPEN_CREATE) restrict_to_owner(path);
  auto db = std::make_unique<SQLite::Database>(path, flags, busy_timeout_ms);
  configure_connection(*db, busy_timeout_ms);
  return db;
}

ConnectionSettings read_settings(SQLite::Database& db) {
  ConnectionSettings s;
  s.journal_mode = db.execAndGet("PRAGMA journal_mode").getString();
  s.synchronous = db.execAndGet("PRAGMA synchronous").getInt();
  s.foreign_keys = db.execAndGet("PRAGMA foreign_keys").getInt() != 0;
  s.busy_timeout_ms = db.execAndGet("PRAGMA busy_timeout").getInt();
  return s;
}

int user_version(SQLite::Database& db) { return db.execAndGet("PRAGMA user_version").getInt(); }

std::optional<std::string> opt_text(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return std::nullopt;
  return st.getColumn(i).getString();
}
std::optional<std::int64_t> opt_int64(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return std::nullopt;
  return st.getColumn(i).getInt64();
}

std::vector<std::uint8_t> read_blob(const SQLite::Statement& st, int i) {
  const SQLite::Column c = st.getColumn(i);
  const auto* p = static_cast<const std::uint8_t*>(c.getBlob());
  const int size = c.getBytes();
  if (p == nullptr || size <= 0) return {};
  return {p, p + size};
}

nlohmann::json parse_json(const SQLite::Statement& st, int i) {
  if (st.isColumnNull(i)) return nullptr;
  // The CHECK (json_valid(...)) constraints keep these parseable; a parse failure would mean
  // the file was edited by hand, and null is the honest answer then.
  nlohmann::json j = nlohmann::json::parse(st.getColumn(i).getString(), nullptr, false);
  return j.is_discarded() ? nlohmann::json() : j;
}

}  // namespace store_detail

using namespace store_detail;

RunStore::RunStore(std::string path, StoreOptions options, std::unique_ptr<SQLite::Database> db)
    : path_(std::move(path)), options_(std::move(options)), db_(std::move(db)) {
  std::random_device rd;
  rng_state_ =
      (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^ static_cast<std::uint64_t>(wall_ms());
  if (!options_.log) options_.log = default_log;
}

RunStore::~RunStore() = default;

std::unique_ptr<RunStore> RunStore::open(const std::string& path, std::string* error,
                                         const StoreOptions& options) {
  std::string local_error;
  std::string& err = error ? *error : local_error;
  if (path.empty() || path == ":memory:" || path.starts_with("file:")) {
    // The writer and the streaming reads open their own connections to the same file.
    err = "run store needs a database file path, not '" + path + "'";
    return nullptr;
  }
  try {
    auto db = open_connection(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE,
                              options.busy_timeout_ms);
    const std::span<const Migration> migrations =
        options.migrations.empty() ? embedded_migrations() : options.migrations;
    if (!migrate(*db, migrations, &err)) return nullptr;
    return std::unique_ptr<RunStore>(new RunStore(path, options, std::move(db)));
  } catch (const SQLite::Exception& e) {
    err = "cannot open run store '" + path + "': " + describe(e);
  } catch (const std::exception& e) {
    err = "cannot open run store '" + path + "': " + e.what();
  }
  return nullptr;
}

void RunStore::report(const std::string& what) {
  error_count_.fetch_add(1);
  {
    std::lock_guard lock(error_mutex_);
    last_error_ = what;
  }
  options_.log("run store: " + what);
}

std::string RunStore::last_error() const {
  std::lock_guard lock(error_mutex_);
  return last_error_;
}

std::string RunStore::new_id(char prefix) {
  // splitmix64: a few random bits so that ids made in the same millisecond differ.
  rng_state_ += 0x9E3779B97F4A7C15ull;
  std::uint64_t z = rng_state_;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%c-%013lld-%08x", prefix, static_cast<long long>(wall_ms()),
                static_cast<unsigned>(z & 0xFFFFFFFFu));
  return buf;
}

int RunStore::schema_version() {
  return guarded("schema_version", -1, [&] {
    std::lock_guard lock(mutex_);
    return user_version(*db_);
  });
}

ConnectionSettings RunStore::connection_settings() {
  return guarded("connection_settings", ConnectionSettings{}, [&] {
    std::lock_guard lock(mutex_);
    return read_settings(*db_);
  });
}

}  // namespace agv
