#pragma once
// What the scenario tests share: the shipped files by name, paper.json with one value changed, and
// the checks that a load reports exactly the problems expected, at their JSON Pointers.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "server/scenario/scenario_loader.hpp"

namespace agv::scenario_test {

using json = nlohmann::json;

inline std::string scenario_path(const std::string& name) {
  return std::string(AGV_SCENARIO_DIR) + "/" + name + ".json";
}

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The shipped scenario `name` as JSON.
inline json scenario_json(const std::string& name) {
  return json::parse(read_text(scenario_path(name)));
}
inline json paper_json() { return scenario_json("paper"); }

/// `j` with `value` at `pointer`, loaded.
inline Result<StationScenario> with(json j, const std::string& pointer, const json& value) {
  j[json::json_pointer(pointer)] = value;
  return parse_scenario(j.dump());
}
/// paper.json with `value` at `pointer`, loaded.
inline Result<StationScenario> paper_with(const std::string& pointer, const json& value) {
  return with(paper_json(), pointer, value);
}

inline bool has_problem(const std::vector<Issue>& issues, const std::string& path,
                        const std::string& substring) {
  return std::any_of(issues.begin(), issues.end(), [&](const Issue& p) {
    return p.pointer == path && p.detail.find(substring) != std::string::npos;
  });
}
inline bool has_problem(const Result<StationScenario>& l, const std::string& path,
                        const std::string& substring) {
  return has_problem(issues_of(l), path, substring);
}

/// One mistake written into paper.json: `value` at `pointer` gives exactly one problem, at `at`,
/// containing `text`.
struct Mistake {
  std::string pointer;
  json value;
  std::string at;
  std::string text;
};

}  // namespace agv::scenario_test

// Asserts exactly one problem, at `path`, containing `substring`.
#define EXPECT_ONLY_PROBLEM(load, path, substring)                         \
  do {                                                                     \
    const ::agv::Result<::agv::StationScenario>& l_ = (load);              \
    EXPECT_FALSE(l_.ok());                                                 \
    EXPECT_EQ(issues_of(l_).size(), 1u) << format_problems(issues_of(l_)); \
    EXPECT_TRUE(::agv::scenario_test::has_problem(l_, path, substring))    \
        << format_problems(issues_of(l_));                                 \
  } while (0)

namespace agv::scenario_test {

/// EXPECT_ONLY_PROBLEM for each mistake, each on its own copy of paper.json.
inline void expect_only_problems(const std::vector<Mistake>& mistakes) {
  for (const Mistake& m : mistakes) {
    SCOPED_TRACE(m.pointer + " = " + m.value.dump());
    EXPECT_ONLY_PROBLEM(paper_with(m.pointer, m.value), m.at, m.text);
  }
}

}  // namespace agv::scenario_test
