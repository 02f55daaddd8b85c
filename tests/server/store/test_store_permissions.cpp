// The database and its -wal and -shm files are readable by their owner only (0600), whatever the
// umask, when the store creates them and when it opens a file left wider by an older version.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include "tests/server/store/run_store_fixture.hpp"

namespace agv::test {
namespace {

unsigned mode_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 07777;  // "missing": never a valid mode here
  return st.st_mode & 0777u;
}

// Restores the umask a test changed.
struct Umask {
  mode_t old;
  explicit Umask(mode_t m) : old(::umask(m)) {}
  ~Umask() { ::umask(old); }
};

TEST_F(RunStoreTest, DatabaseWalAndShmAreCreatedOwnerOnly) {
  const Umask wide(0);  // nothing masked: SQLite alone would create 0644
  auto store = open_store();
  ASSERT_TRUE(store);
  auto writer = start_writer();
  ASSERT_TRUE(writer);
  ASSERT_TRUE(store->put_scenario("perm", nlohmann::json{{"name", "perm"}}));  // the WAL is written
  EXPECT_EQ(mode_of(path_), 0600u);
  EXPECT_EQ(mode_of(path_ + "-wal"), 0600u);
  EXPECT_EQ(mode_of(path_ + "-shm"), 0600u);
}

TEST_F(RunStoreTest, AnOlderWorldReadableDatabaseIsNarrowedAtOpen) {
  {
    auto store = open_store();
    ASSERT_TRUE(store);
  }
  ASSERT_EQ(::chmod(path_.c_str(), 0644), 0);
  auto store = open_store();
  ASSERT_TRUE(store);
  EXPECT_EQ(mode_of(path_), 0600u);
}

}  // namespace
}  // namespace agv::test
