// `agv-station vfh --cases`: golden lines come back equal to their `expect`; bad lines are
// reported with line number and JSON path, skipped, and make the run return 1.
#include "server/cli/vfh_cases.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace agv {
namespace {

using nlohmann::json;

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream s(text);
  std::string l;
  while (std::getline(s, l)) v.push_back(l);
  return v;
}

std::string golden_path(const char* name) {
  return std::string(AGV_TEST_DATA_DIR) + "/vfh-golden/" + name;
}

// Compares one output line with the golden case's expectations (README tolerances).
void expect_matches(const json& got, const json& golden) {
  ASSERT_EQ(got.at("id"), golden.at("id"));
  const auto& steps = golden.at("steps");
  ASSERT_EQ(got.at("steps").size(), steps.size());
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const auto& e = steps[i].at("expect");
    const auto& g = got.at("steps")[i];
    const std::string where = golden.at("id").get<std::string>() + " step " + std::to_string(i);
    if (e.at("steering").is_null()) {
      EXPECT_TRUE(g.at("steering").is_null()) << where;
    } else {
      ASSERT_TRUE(g.at("steering").is_number()) << where;
      EXPECT_NEAR(g.at("steering").get<double>(), e.at("steering").get<double>(), 1e-9) << where;
    }
    ASSERT_EQ(g.at("polar").size(), e.at("polar").size()) << where;
    for (std::size_t k = 0; k < e.at("polar").size(); ++k)
      ASSERT_NEAR(g.at("polar")[k].get<double>(), e.at("polar")[k].get<double>(), 1e-9) << where;
    EXPECT_EQ(g.at("binary"), e.at("binary")) << where;
    EXPECT_EQ(g.at("masked"), e.at("masked")) << where;
  }
}

TEST(VfhCases, GoldenFilesRoundTripToTheirExpectations) {
  std::size_t cases = 0;
  for (const char* name : {"matlab-n180.jsonl", "matlab-n360.jsonl"}) {
    std::ifstream f(golden_path(name));
    ASSERT_TRUE(f.good()) << name;
    std::stringstream in;
    in << f.rdbuf();
    const auto golden = lines_of(in.str());
    std::ostringstream out, err;
    EXPECT_EQ(run_vfh_cases(in, out, err), 0);
    EXPECT_EQ(err.str(), "");
    const auto got = lines_of(out.str());
    ASSERT_EQ(got.size(), golden.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      expect_matches(json::parse(got[i]), json::parse(golden[i]));
      ++cases;
    }
  }
  EXPECT_EQ(cases, 254u);
}

TEST(VfhCases, PrintsFullPrecisionDoubles) {
  // Hand-checked case: one sector-midpoint reading; density = dmax − r = 4 − 1/3.
  const std::string line =
      R"({"id":"p","config":{"sectors":36,"distance_limits":[0.05,4],"robot_radius":0.1,)"
      R"("safety_distance":0.1,"min_turning_radius":0.1,"weights":[5,2,2],"thresholds":[3,10],)"
      R"("narrow_opening":0.8},"steps":[{"ranges":[0.3333333333333333],"angles":[0.0],"target":0}]})";
  std::istringstream in(line);
  std::ostringstream out, err;
  ASSERT_EQ(run_vfh_cases(in, out, err), 0) << err.str();
  const json j = json::parse(out.str());
  // Sector 17 (−5°) is covered: γ = asin(0.2/0.3333) = 0.6435 rad. 4 − 0.333… in doubles:
  EXPECT_EQ(j["steps"][0]["polar"][17].get<double>(), 4.0 - 0.3333333333333333);
  EXPECT_NE(out.str().find("3.6666666666666665"), std::string::npos) << out.str();
}

TEST(VfhCases, BadLinesAreReportedSkippedAndCounted) {
  auto make_cfg = [](const char* sectors, const char* weights) {
    std::ostringstream o;
    o << R"("config":{"sectors":)" << sectors
      << R"(,"distance_limits":[0.05,2],"robot_radius":0.1,"safety_distance":0.1,)"
      << R"("min_turning_radius":0.1,"weights":)" << weights
      << R"(,"thresholds":[1,2],"narrow_opening":0.8})";
    return o.str();
  };
  const std::string cfg = make_cfg("20", "[5,2,2]");
  const std::string good_step = R"({"ranges":[1.0,null],"angles":[0.0,0.5],"target":0.1})";
  auto with_cfg = [&](const std::string& id, const std::string& c, const std::string& steps) {
    std::ostringstream o;  // (not operator+ chains: GCC 12 -Wrestrict false positive)
    o << R"({"id":")" << id << R"(",)" << c << R"(,"steps":)" << steps << "}";
    return o.str();
  };
  std::string big_ranges = "[";
  for (int i = 0; i < 100000; ++i) big_ranges += (i ? ",1.0" : "1.0");
  big_ranges += "]";
  std::string deep(100000, '[');
  const std::vector<std::string> input = {
      with_cfg("good-1", cfg, "[" + good_step + "]"),                         // 1
      "not json at all",                                                      // 2
      R"({"id":"x"})",                                                        // 3
      with_cfg("s", R"("config":{"sectors":"180"})", "[]"),                   // 4
      with_cfg("n", cfg, R"([{"ranges":["NaN"],"angles":[0],"target":0}])"),  // 5
      with_cfg("m", cfg, R"([{"ranges":[1,2,3],"angles":[0],"target":0}])"),  // 6
      with_cfg("h", cfg, "[{\"ranges\":" + big_ranges + ",\"angles\":[0,1,2],\"target\":0}]"),
      with_cfg("z", make_cfg("0", "[5,2,2]"), "[]"),                     // 8
      with_cfg("b", make_cfg("1e300", "[5,2,2]"), "[]"),                 // 9
      with_cfg("t", cfg, R"([{"ranges":[1],"angles":[0]}])"),            // 10
      "",                                                                // 11 blank
      deep,                                                              // 12
      with_cfg("w", make_cfg("20", "[5,2]"), "[]"),                      // 13
      R"([1,2,3])",                                                      // 14
      with_cfg("good-2", cfg, "[" + good_step + "," + good_step + "]"),  // 15
  };
  std::string text;
  for (const auto& l : input) text += l + "\n";
  std::istringstream in(text);
  std::ostringstream out, err;
  EXPECT_EQ(run_vfh_cases(in, out, err), 2);
  const auto got = lines_of(out.str());
  ASSERT_EQ(got.size(), 2u) << out.str();
  EXPECT_EQ(json::parse(got[0])["id"], "good-1");
  EXPECT_EQ(json::parse(got[1])["id"], "good-2");
  EXPECT_EQ(json::parse(got[1])["steps"].size(), 2u);
  const std::string e = err.str();
  for (const char* want : {
           "line 2: $: not valid JSON",
           "line 3: $.config: missing",
           "line 4: $.config.sectors: expected a number, got string",
           "line 5: $.steps[0].ranges[0]: expected a number, got string",
           "line 6: $.steps[0]: ranges has 3 values, angles 1",
           "line 7: $.steps[0]: ranges has 100000 values, angles 3",
           "line 8: $.config: invalid configuration: sectors must be in",
           "line 9: $.config.sectors: expected an integer",
           "line 10: $.steps[0].target: missing",
           "line 12: $: nested deeper than",
           "line 13: $.config.weights: expected an array of 3 numbers",
           "line 14: $: expected an object",
       }) {
    EXPECT_NE(e.find(want), std::string::npos) << "missing \"" << want << "\" in:\n" << e;
  }
  EXPECT_EQ(e.find("line 11"), std::string::npos);  // blank lines are not errors
  EXPECT_EQ(e.find("line 1:"), std::string::npos);
  EXPECT_EQ(e.find("line 15"), std::string::npos);
}

TEST(VfhCases, OtherVariantsRunTheSameLines) {
  std::ifstream f(golden_path("matlab-n360.jsonl"));
  std::string line;
  ASSERT_TRUE(std::getline(f, line));
  for (auto v : {VfhVariant::paper, VfhVariant::classic}) {
    std::istringstream in(line);
    std::ostringstream out, err;
    EXPECT_EQ(run_vfh_cases(in, out, err, v), 0) << err.str();
    const json j = json::parse(out.str());
    const json g = json::parse(line);
    ASSERT_EQ(j["steps"].size(), g["steps"].size());
    const auto n = g["config"]["sectors"].get<std::size_t>();
    for (const auto& s : j["steps"]) {
      EXPECT_EQ(s["polar"].size(), n);
      EXPECT_EQ(s["masked"].size(), n);
    }
  }
}

}  // namespace
}  // namespace agv
