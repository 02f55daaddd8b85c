// Every sub-command of the agv-station executable against wrong and hostile inputs: missing
// files, directories, unreadable files, binary garbage, empty files, malformed and hostile
// documents, bad addresses and paths, unknown commands and options. Each must end with exit code
// 2 and a message naming what is wrong, never a signal, an uncaught exception or a hang (each run
// is bounded by timeout(1)); inputs are left as they were.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/server/server_test_env.hpp"
#include "tests/server/shell_command.hpp"

namespace agv {
namespace {

namespace fs = std::filesystem;

using Outcome = test::CommandOutcome;

Outcome run_station(const fs::path& cwd, const std::string& args) {
  return test::run_shell("cd '" + cwd.string() + "' && timeout -s KILL 20 " + AGV_BINARY + " " +
                         args + " </dev/null 2>&1");
}

/// The inputs, in a temporary directory that is the commands' working directory.
struct Inputs {
  fs::path dir = test::make_temp_dir("cli-sweep");
  Inputs() {
    fs::create_directories(dir / "adir");
    std::string garbage;
    for (int i = 0; i < 4096; ++i) garbage += static_cast<char>((i * 7919 + 13) % 256);
    std::ofstream(dir / "garbage.bin", std::ios::binary) << garbage;
    std::ofstream(dir / "unreadable.json", std::ios::binary) << garbage;
    fs::permissions(dir / "unreadable.json", fs::perms::none);
    std::ofstream(dir / "empty.json").flush();
    std::ofstream(dir / "empty.db").flush();
    std::ofstream(dir / "malformed.json") << R"({"name": "x", "vehicles": [)";
    std::ofstream(dir / "deep.json") << std::string(200'000, '[') << std::string(200'000, ']');
    std::ofstream(dir / "huge_number.json")
        << R"({"name":"x","params":{"grid":{"resolution_m":1e999}},"vehicles":[]})";
    std::ofstream(dir / "not_a_scenario.json") << "[1, 2, 3]";
    std::ofstream(dir / "huge_world.json")
        << R"({"name":"huge","world":{"bounds":{"min_x_m":-1000000,"min_y_m":-10,
          "max_x_m":1000000,"max_y_m":10}},"vehicles":[{"id":"a","pose":[0,0,0]}],
          "mission":{"leader":"a","followers":[],"waypoints":[[1,0]]}})";
  }
  ~Inputs() {
    std::error_code ec;
    fs::permissions(dir / "unreadable.json", fs::perms::owner_all, ec);
    fs::remove_all(dir, ec);
  }
};

struct Case {
  std::string args;
  std::string says;  ///< a part of the message
};

void expect_refused(const Inputs& in, const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    const Outcome o = run_station(in.dir, c.args);
    EXPECT_TRUE(o.exited) << c.args << ": ended by a signal (or the 20 s bound)\n" << o.output;
    EXPECT_EQ(o.code, 2) << c.args << "\n" << o.output;
    EXPECT_NE(o.output.find(c.says), std::string::npos)
        << c.args << ": the message should say \"" << c.says << "\"\n"
        << o.output;
    for (const char* never : {"terminate called", "internal error", "Segmentation", "what()"})
      EXPECT_EQ(o.output.find(never), std::string::npos) << c.args << "\n" << o.output;
  }
}

const std::string kScenario = std::string(AGV_SCENARIO_DIR) + "/paper.json";

TEST(CliSweep, SimulateRefusesEveryBadScenarioAndCsvPath) {
  Inputs in;
  const std::string sim = "simulate --no-progress --duration 0.1 ";
  expect_refused(in,
                 {
                     {sim + "--scenario missing.json", "missing.json"},
                     {sim + "--scenario adir", "adir"},
                     {sim + "--scenario unreadable.json", "unreadable.json"},
                     {sim + "--scenario garbage.bin", "malformed JSON"},
                     {sim + "--scenario empty.json", "malformed JSON"},
                     {sim + "--scenario malformed.json", "malformed JSON"},
                     {sim + "--scenario deep.json", "nested deeper than 64"},
                     {sim + "--scenario huge_number.json", "/params/grid/resolution_m"},
                     {sim + "--scenario not_a_scenario.json", "(root)"},
                     {sim + "--scenario huge_world.json", "/world/bounds"},
                     {sim + "--scenario " + kScenario + " --csv adir", "is a directory"},
                     {sim + "--scenario " + kScenario + " --csv no/such/dir.csv", "does not exist"},
                     {sim + "--scenario " + kScenario + " --duration -1", "--duration"},
                     {sim + "--scenario " + kScenario + " --seed x", "--seed"},
                     {"simulate", "--scenario is required"},
                 });
}

TEST(CliSweep, VfhRefusesBadCaseFiles) {
  Inputs in;
  expect_refused(in, {
                         {"vfh --cases missing.jsonl", "does not exist"},
                         {"vfh --cases adir", "is a directory"},
                         {"vfh --cases garbage.bin", "not valid JSON"},
                         {"vfh --cases empty.json", "no cases"},
                         {"vfh --cases deep.json", "nested deeper"},
                         {"vfh --cases huge_number.json", "line 1"},
                         {"vfh --cases malformed.json --variant nonsense", "--variant"},
                     });
}

TEST(CliSweep, ServeRefusesBadDatabasesScenariosAndAddresses) {
  Inputs in;
  const std::string serve = "serve --http 127.0.0.1:0 --mavlink-udp off --json-udp off ";
  expect_refused(in, {
                         {serve + "--db no/such/dir/station.db", "no/such/dir"},
                         {serve + "--db adir", "adir"},
                         {serve + "--db garbage.bin", "not a database"},
                         {serve + "--db s1.db --scenario missing.json", "missing.json"},
                         {serve + "--db s2.db --scenario garbage.bin", "malformed JSON"},
                         {serve + "--db s3.db --scenario deep.json", "nested deeper"},
                         {serve + "--db s4.db --speed fast", "--speed"},
                         {"serve --http nonsense --db s5.db", "--http must be HOST:PORT"},
                         {"serve --http 127.0.0.1:99999 --db s6.db", "--http must be HOST:PORT"},
                         {serve + "--db s7.db --max-runs 0", "--max-runs"},
                         {serve + "--db s8.db --web missing", "--web missing is not a directory"},
                         {serve + "--db s9.db --web garbage.bin", "is not a directory"},
                     });
  // The garbage file given as a database is not written to.
  EXPECT_EQ(fs::file_size(in.dir / "garbage.bin"), 4096u);
}

TEST(CliSweep, ExportRefusesBadDatabasesRunsAndOutputPaths) {
  Inputs in;
  expect_refused(in, {
                         {"export --db missing.db --run r --out o.mcap", "no database"},
                         {"export --db adir --run r --out o.mcap", "no database"},
                         {"export --db garbage.bin --run r --out o.mcap", "not a station database"},
                         {"export --db empty.db --run r --out o.mcap", "not a station database"},
                         {"export --db unreadable.json --run r --out o.mcap", "unreadable.json"},
                         {"export --db garbage.bin --run r", "--out is required"},
                     });
  EXPECT_EQ(fs::file_size(in.dir / "empty.db"), 0u) << "an empty file stays empty";
  EXPECT_FALSE(fs::exists(in.dir / "o.mcap"));
}

TEST(CliSweep, VehicleRefusesBadAddressesPosesAndReportPaths) {
  Inputs in;
  const std::string veh = "vehicle --id agv1 --duration 0.2 ";
  expect_refused(in, {
                         {veh + "--gcs nonsense", "--gcs must be HOST:PORT"},
                         {veh + "--gcs 127.0.0.1:99999", "--gcs must be HOST:PORT"},
                         {veh + "--gcs 127.0.0.1:0", "--gcs must be HOST:PORT"},
                         {veh + "--protocol json --gcs :14560", "--gcs must be HOST:PORT"},
                         {veh + "--report adir", "is a directory"},
                         {veh + "--report no/such/dir/r.json", "does not exist"},
                         {veh + "--pose 1,2", "--pose"},
                         {veh + "--origin 91,0", "--origin"},
                         {veh + "--rate-hz 0", "--rate-hz"},
                         {veh + "--protocol carrier-pigeon", "--protocol"},
                         {"vehicle --id agv1 --id agv2", "--mocap"},
                     });
}

TEST(CliSweep, TokenRefusesBadRolesNamesDatabasesAndUnknownTokens) {
  Inputs in;
  // A real database with one valid and one revoked token, made by the command itself.
  ASSERT_EQ(run_station(in.dir, "token add --role operator --name otto --db t.db").code, 0);
  ASSERT_EQ(run_station(in.dir, "token add --role viewer --name rex --db t.db").code, 0);
  ASSERT_EQ(run_station(in.dir, "token revoke --name rex --db t.db").code, 0);
  const std::string long_name(65, 'a');
  expect_refused(in,
                 {
                     {"token", "A subcommand is required"},
                     {"token add --name n --db t.db", "--role is required"},
                     {"token add --role operator --db t.db", "--name is required"},
                     {"token add --role boss --name n --db t.db", "--role must be"},
                     {"token add --role Admin --name n --db t.db", "--role must be"},
                     {"token add --role admin --name 'a b' --db t.db", "--name"},
                     {"token add --role admin --name '' --db t.db", "--name"},
                     {"token add --role admin --name " + long_name + " --db t.db", "1..64"},
                     {"token add --role admin --name 'x;rm' --db t.db", "may hold only"},
                     {"token add --role admin --name otto --db t.db", "exists already"},
                     {"token add --role admin --name rex --db t.db", "never reused"},
                     {"token revoke --name rex --db t.db", "already revoked"},
                     {"token revoke --name nobody --db t.db", "no token named nobody"},
                     {"token revoke --db t.db", "--name is required"},
                     {"token list --db missing.db", "no database there"},
                     {"token revoke --name otto --db missing.db", "no database there"},
                     {"token list --db adir", "adir"},
                     {"token add --role admin --name n --db adir", "adir"},
                     {"token list --db garbage.bin", "not a station database"},
                     {"token add --role admin --name n --db garbage.bin", "not a station database"},
                     {"token list --db empty.db", "not a station database"},
                     {"token list --db unreadable.json", "unreadable.json"},
                     {"token add --role admin --name n --db no/such/dir/t.db", "no/such/dir"},
                     {"token list --bogus", "--bogus"},
                 });
  EXPECT_EQ(fs::file_size(in.dir / "garbage.bin"), 4096u) << "never written";
  EXPECT_EQ(fs::file_size(in.dir / "empty.db"), 0u) << "list does not make a database";
  EXPECT_FALSE(fs::exists(in.dir / "missing.db"));
  // Nothing refused changed the tokens: otto still valid, rex revoked, no "n".
  const Outcome list = run_station(in.dir, "token list --db t.db");
  ASSERT_EQ(list.code, 0) << list.output;
  EXPECT_NE(list.output.find("otto"), std::string::npos);
  EXPECT_EQ(list.output.find(" n "), std::string::npos) << list.output;
}

TEST(CliSweep, UnknownCommandsAndOptionsExitTwoAndHelpExitsZero) {
  Inputs in;
  expect_refused(in, {
                         {"", "A subcommand is required"},
                         {"bogus", "unknown sub-command 'bogus'"},
                         {"--bogus", "A subcommand is required"},
                         {"simulate --scenario x --bogus", "--bogus"},
                     });
  for (const std::string help :
       {"--help", "simulate --help", "serve --help", "vfh --help", "vehicle --help",
        "export --help", "token --help", "token add --help", "--version"}) {
    const Outcome o = run_station(in.dir, help);
    EXPECT_TRUE(o.exited && o.code == 0) << help << "\n" << o.output;
    EXPECT_NE(o.output.find("agv-station"), std::string::npos) << help << "\n" << o.output;
  }
}

}  // namespace
}  // namespace agv
