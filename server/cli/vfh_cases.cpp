#include "server/cli/vfh_cases.hpp"

#include <cmath>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace agv {

namespace {

using nlohmann::json;

/// A field error: the JSON path ($.a.b[3]) and what is wrong with it.
struct FieldError {
  std::string path;
  std::string what;
};

struct StepInput {
  std::vector<double> ranges, angles;
  double target = 0.0;
};

struct Case {
  std::string id;
  VfhParams params;
  std::vector<StepInput> steps;
};

std::string index_path(const std::string& base, std::size_t i) {
  return base + "[" + std::to_string(i) + "]";
}

const json& field(const json& obj, const char* key, const std::string& path) {
  const auto it = obj.find(key);
  if (it == obj.end()) throw FieldError{path + "." + key, "missing"};
  return *it;
}

double number(const json& v, const std::string& path) {
  if (!v.is_number())
    throw FieldError{path, "expected a number, got " + std::string(v.type_name())};
  return v.get<double>();
}

double finite_number(const json& v, const std::string& path) {
  const double x = number(v, path);
  if (!std::isfinite(x)) throw FieldError{path, "must be finite"};
  return x;
}

std::vector<double> fixed_array(const json& v, std::size_t n, const std::string& path) {
  if (!v.is_array() || v.size() != n)
    throw FieldError{path, "expected an array of " + std::to_string(n) + " numbers"};
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(finite_number(v[i], index_path(path, i)));
  return out;
}

int integer(const json& v, const std::string& path) {
  const double x = finite_number(v, path);
  if (x != std::floor(x) || x < std::numeric_limits<int>::min() ||
      x > std::numeric_limits<int>::max())
    throw FieldError{path, "expected an integer"};
  return static_cast<int>(x);
}

VfhParams parse_config(const json& c, VfhVariant variant) {
  const std::string p = "$.config";
  if (!c.is_object()) throw FieldError{p, "expected an object"};
  VfhParams v;
  v.variant = variant;
  v.sectors = integer(field(c, "sectors", p), p + ".sectors");
  // controllerVFH's setters store DistanceLimits and HistogramThresholds as [min max].
  auto limits = fixed_array(field(c, "distance_limits", p), 2, p + ".distance_limits");
  v.distance_min_m = std::min(limits[0], limits[1]);
  v.distance_max_m = std::max(limits[0], limits[1]);
  v.robot_radius_m = finite_number(field(c, "robot_radius", p), p + ".robot_radius");
  v.safety_distance_m = finite_number(field(c, "safety_distance", p), p + ".safety_distance");
  v.min_turning_radius_m =
      finite_number(field(c, "min_turning_radius", p), p + ".min_turning_radius");
  const auto w = fixed_array(field(c, "weights", p), 3, p + ".weights");
  v.target_weight = w[0];
  v.current_weight = w[1];
  v.previous_weight = w[2];
  const auto t = fixed_array(field(c, "thresholds", p), 2, p + ".thresholds");
  v.threshold_low = std::min(t[0], t[1]);
  v.threshold_high = std::max(t[0], t[1]);
  v.narrow_opening_rad = finite_number(field(c, "narrow_opening", p), p + ".narrow_opening");
  const auto errors = v.validate();
  if (!errors.empty()) {
    std::string msg = "invalid configuration:";
    for (const auto& e : errors) msg += " " + e + ";";
    throw FieldError{p, msg};
  }
  return v;
}

StepInput parse_step(const json& s, const std::string& p) {
  if (!s.is_object()) throw FieldError{p, "expected an object"};
  StepInput step;
  const json& ranges = field(s, "ranges", p);
  const json& angles = field(s, "angles", p);
  if (!ranges.is_array()) throw FieldError{p + ".ranges", "expected an array"};
  if (!angles.is_array()) throw FieldError{p + ".angles", "expected an array"};
  if (ranges.size() != angles.size())
    throw FieldError{p, "ranges has " + std::to_string(ranges.size()) + " values, angles " +
                            std::to_string(angles.size())};
  if (ranges.size() > kVfhCasesMaxReadings)
    throw FieldError{p + ".ranges",
                     "more than " + std::to_string(kVfhCasesMaxReadings) + " readings"};
  step.ranges.reserve(ranges.size());
  step.angles.reserve(angles.size());
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const json& r = ranges[i];
    // null = no return (MATLAB NaN); an out-of-range number such as 1e400 is just filtered out.
    step.ranges.push_back(r.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                      : number(r, index_path(p + ".ranges", i)));
    step.angles.push_back(finite_number(angles[i], index_path(p + ".angles", i)));
  }
  step.target = finite_number(field(s, "target", p), p + ".target");
  return step;
}

Case parse_case(const json& j, VfhVariant variant) {
  if (!j.is_object()) throw FieldError{"$", "expected an object"};
  Case c;
  const json& id = field(j, "id", "$");
  if (!id.is_string()) throw FieldError{"$.id", "expected a string"};
  c.id = id.get<std::string>();
  c.params = parse_config(field(j, "config", "$"), variant);
  const json& steps = field(j, "steps", "$");
  if (!steps.is_array()) throw FieldError{"$.steps", "expected an array"};
  if (steps.size() > kVfhCasesMaxSteps)
    throw FieldError{"$.steps", "more than " + std::to_string(kVfhCasesMaxSteps) + " steps"};
  for (std::size_t i = 0; i < steps.size(); ++i)
    c.steps.push_back(parse_step(steps[i], index_path("$.steps", i)));
  return c;
}

/// Rejects lines nested deeper than the golden format ever is, before the parser sees them.
bool nesting_ok(const std::string& line) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char ch : line) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (ch == '\\')
        escaped = true;
      else if (ch == '"')
        in_string = false;
      continue;
    }
    if (ch == '"')
      in_string = true;
    else if (ch == '[' || ch == '{') {
      if (++depth > kVfhCasesMaxDepth) return false;
    } else if (ch == ']' || ch == '}') {
      --depth;
    }
  }
  return true;
}

json run_case(const Case& c) {
  Vfh vfh(c.params);
  json steps = json::array();
  VfhResult r;
  for (const auto& s : c.steps) {
    VfhInput in;
    in.ranges = s.ranges;
    in.angles = s.angles;
    in.target_rad = s.target;
    vfh.step(in, r);
    json o;
    o["steering"] = r.steering_rad ? json(*r.steering_rad) : json(nullptr);
    o["polar"] = r.polar;
    o["binary"] = r.binary;
    o["masked"] = r.masked;
    steps.push_back(std::move(o));
  }
  return json{{"id", c.id}, {"steps", std::move(steps)}};
}

}  // namespace

int run_vfh_cases(std::istream& in, std::ostream& out, std::ostream& err, VfhVariant variant) {
  std::string line;
  std::size_t line_no = 0;
  bool failed = false;
  std::size_t cases = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    ++cases;
    const std::string where = "line " + std::to_string(line_no) + ": ";
    try {
      if (!nesting_ok(line)) {
        throw FieldError{"$", "nested deeper than " + std::to_string(kVfhCasesMaxDepth)};
      }
      json j;
      try {
        j = json::parse(line);
      } catch (const json::parse_error& e) {
        throw FieldError{"$", std::string("not valid JSON: ") + e.what()};
      }
      const Case c = parse_case(j, variant);
      // Dump with the defaults: doubles round-trip, invalid UTF-8 in an id is replaced, not
      // thrown on.
      out << run_case(c).dump(-1, ' ', false, json::error_handler_t::replace) << '\n';
    } catch (const FieldError& e) {
      err << where << e.path << ": " << e.what << '\n';
      failed = true;
    } catch (const std::exception& e) {
      err << where << "$: " << e.what() << '\n';
      failed = true;
    }
  }
  if (cases == 0) {
    err << "no cases: the input has no line that is not blank\n";
    return 2;
  }
  return failed ? 2 : 0;
}

}  // namespace agv
