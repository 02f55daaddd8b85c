// The agv-station executable end to end: simulate's summary line and exit codes, vfh's output.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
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

}  // namespace
