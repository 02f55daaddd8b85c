// The agv-station executable end to end: simulate's summary line and exit codes, vfh's output.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/server/shell_command.hpp"

namespace {

struct Result {
  int exit_code = -1;
  std::string out;
};

// Runs agv-station with `args`, capturing stdout (stderr to stdout when merge_stderr).
Result run(const std::string& args, bool merge_stderr = false) {
  const agv::test::CommandOutcome o = agv::test::run_shell(
      std::string(AGV_BINARY) + " " + args + (merge_stderr ? " 2>&1" : " 2>/dev/null"));
  return Result{o.code, o.output};
}

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const auto pos = t.rfind('\n');
  return pos == std::string::npos ? t : t.substr(pos + 1);
}

std::filesystem::path temp_dir() {
  auto d = std::filesystem::temp_directory_path() /
           ("agv-cli-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::filesystem::create_directories(d);
  return d;
}

TEST(Cli, SimulatePrintsTheSummaryAsTheLastLineAndWritesTheCsv) {
  const auto dir = temp_dir();
  const auto csv = dir / "paper.csv";
  const Result r =
      run("simulate --scenario " AGV_SCENARIO_DIR "/paper.json --duration 5 --csv " + csv.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(last_line(r.out));
  for (const char* key :
       {"goal_reached", "collisions", "min_inter_agv_distance_m", "min_obstacle_clearance_m",
        "formation_rms_error_m", "final_formation_error_m", "sim_time_s", "wall_time_s",
        "real_time_factor", "state_hash"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_DOUBLE_EQ(j["sim_time_s"].get<double>(), 5.0);  // --duration 5 at 20 Hz: 100 steps
  EXPECT_EQ(j["steps"], 100);
  EXPECT_EQ(j["state_hash"].get<std::string>().size(), 16u);
  // One header row plus 3 vehicles × 101 states (t = 0 and after each of the 100 steps).
  std::ifstream in(csv);
  std::string line;
  int rows = 0;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("t_s,id,role,x_m,y_m,theta_rad,v_mps,omega_radps,", 0), 0u);
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 3 * 101);
  std::filesystem::remove_all(dir);
}

TEST(Cli, SameSeedSameHashAcrossProcesses) {
  const std::string args =
      "simulate --scenario " AGV_SCENARIO_DIR "/paper.json --duration 20 --noise 0.01";
  // 20 s: the formation meets the first obstacle, where noisy ranges change VFH+ decisions.
  const auto a = nlohmann::json::parse(last_line(run(args + " --seed 3").out));
  const auto b = nlohmann::json::parse(last_line(run(args + " --seed 3").out));
  const auto c = nlohmann::json::parse(last_line(run(args + " --seed 4").out));
  EXPECT_EQ(a["state_hash"], b["state_hash"]);
  EXPECT_NE(a["state_hash"], c["state_hash"]);
}

TEST(Cli, BadScenarioExitsTwoAndNamesEveryProblem) {
  const auto dir = temp_dir();
  const auto bad = dir / "bad.json";
  std::ofstream(bad) << R"({"name": "x", "vehicles": [{"id": "a", "pose": [0, 0]}], "bogus": 1})";
  const Result r = run("simulate --scenario " + bad.string(), true);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("/bogus"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/vehicles/0/pose"), std::string::npos) << r.out;
  const Result missing = run("simulate --scenario " + (dir / "nope.json").string(), true);
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.out.find("nope.json"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Cli, VehicleOriginFlagIsParsedCheckedAndReported) {
  // The MAVLink emulator's EKF origin: lat,lon[,alt] or none; bad values exit 2 with the reason.
  // --gcs at the discard port: nothing listens, sends fail and are only counted.
  const std::string base = "vehicle --protocol mavlink --id agv4 --gcs 127.0.0.1:9 --duration 0.2";
  for (const char* bad : {"91,0", "0,181", "abc", "1,2,", "1;2", "1,2,3,4"}) {
    const Result r = run(base + " --origin '" + bad + "'", true);
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.out;
    EXPECT_NE(r.out.find("--origin must be lat,lon[,alt]"), std::string::npos)
        << bad << ": " << r.out;
  }
  const auto dir = temp_dir();
  auto report = [&](const std::string& flag) {
    const auto path = dir / "report.json";
    std::filesystem::remove(path);
    const Result r = run(base + flag + " --report " + path.string(), true);
    EXPECT_EQ(r.exit_code, 0) << flag << ": " << r.out;
    std::ifstream in(path);
    return nlohmann::json::parse(in)["vehicles"][0]["origin"];
  };
  const auto given = report(" --origin 52.5162746,13.3777041,34");
  EXPECT_EQ(given["lat_e7"], 525162746);
  EXPECT_EQ(given["lon_e7"], 133777041);
  EXPECT_EQ(given["alt_mm"], 34000);
  EXPECT_EQ(report(" --origin -33.7,151.1")["alt_mm"], 0);
  const auto dflt = report("");  // ArduPilot SITL's home (CMAC)
  EXPECT_EQ(dflt["lat_e7"], -353632610);
  EXPECT_EQ(dflt["lon_e7"], 1491652300);
  EXPECT_EQ(dflt["alt_mm"], 584000);
  EXPECT_TRUE(report(" --origin none").is_null());
}

TEST(Cli, VfhCasesPrintsOneLinePerCase) {
  const auto dir = temp_dir();
  const auto cases = dir / "cases.jsonl";
  {
    // The first line of the golden 360-sector file, and a broken line.
    std::ifstream golden(AGV_TEST_DATA_DIR "/vfh-golden/matlab-n360.jsonl");
    std::string first;
    std::getline(golden, first);
    std::ofstream(cases) << first << "\n{not json\n";
  }
  const Result r = run("vfh --cases " + cases.string());
  EXPECT_EQ(r.exit_code, 2);  // one bad line
  std::istringstream lines(r.out);
  std::string line;
  int n = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j.contains("steps"));
    ++n;
  }
  EXPECT_EQ(n, 1);
  const Result usage = run("vfh", true);
  EXPECT_NE(usage.exit_code, 0);
  EXPECT_NE(usage.out.find("--cases"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// token add prints the token alone, once (43 base64url characters, 32 random bytes); the database
// keeps its SHA-256 only; token list shows names, roles and times, never a token or a hash.
TEST(Cli, TokenAddListRevoke) {
  const auto dir = temp_dir();
  const std::string db = " --db " + (dir / "t.db").string();
  const Result a = run("token add --role operator --name otto" + db);
  const Result b = run("token add --role admin --name ada" + db);
  ASSERT_EQ(a.exit_code, 0);
  ASSERT_EQ(b.exit_code, 0);
  const std::string token = last_line(a.out);
  EXPECT_EQ(a.out, token + "\n") << "stdout is the token alone";
  EXPECT_EQ(token.size(), 43u);
  EXPECT_EQ(
      token.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_"),
      std::string::npos);
  EXPECT_NE(token, last_line(b.out));
  EXPECT_EQ(run("token revoke --name otto" + db).exit_code, 0);
  const Result list = run("token list" + db);
  ASSERT_EQ(list.exit_code, 0);
  std::istringstream lines(list.out);
  std::string header, first, second, extra;
  std::getline(lines, header);
  std::getline(lines, first);
  std::getline(lines, second);
  EXPECT_FALSE(std::getline(lines, extra));
  EXPECT_EQ(header.substr(0, 4), "NAME");
  EXPECT_EQ(first.substr(0, 3), "ada");  // by name
  EXPECT_NE(first.find("admin"), std::string::npos);
  EXPECT_EQ(first.substr(first.size() - 1), "-") << "not revoked: " << first;
  EXPECT_EQ(second.substr(0, 4), "otto");
  EXPECT_EQ(second.substr(second.size() - 1), "Z") << "revoked at an ISO time: " << second;
  EXPECT_EQ(list.out.find(token), std::string::npos);
  // The stored hash is the token's SHA-256, which the list never shows.
  const agv::test::CommandOutcome hash =
      agv::test::run_shell("printf %s '" + token + "' | sha256sum | cut -c1-64");
  ASSERT_EQ(hash.code, 0);
  const std::string h = last_line(hash.output);
  EXPECT_EQ(h.size(), 64u);
  std::ifstream file(dir / "t.db", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_EQ(list.out.find(h), std::string::npos);
  EXPECT_EQ(bytes.find(token), std::string::npos) << "the token itself is never stored";
  std::filesystem::remove_all(dir);
}

}  // namespace
