#pragma once
// Private to server/scenario/: what reading, validating and writing a scenario file share — the
// problem list with its bookkeeping, JSON Pointer helpers, the spelling of every enumeration and
// the field table of every parameter group. Not a public interface:
// other parts use scenario_loader.hpp.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/param_range.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "sim/scenario.hpp"

namespace agv::scenario_detail {

using json = nlohmann::json;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Problems, with the bookkeeping that keeps one mistake from being reported twice.

/// A problem plus an optional second location it depends on (e.g. the other vehicle of an
/// overlap), so that it can be dropped when either location failed to parse.
struct Finding {
  std::string path;
  std::string message;
  std::string related;
};

struct Problems {
  std::vector<Finding> findings;
  /// Locations whose value could not be read (wrong type, missing): the struct holds a default
  /// there, so semantic checks touching them would report consequences, not causes.
  std::vector<std::string> broken;

  void add(std::string path, std::string message, std::string related = {}) {
    findings.push_back({std::move(path), std::move(message), std::move(related)});
  }
  /// A parse-level problem: also marks `path` as broken.
  void fail(const std::string& path, std::string message) {
    broken.push_back(path);
    add(path, std::move(message));
  }
  bool has_path(const std::string& path) const {
    return std::any_of(findings.begin(), findings.end(),
                       [&](const Finding& f) { return f.path == path; });
  }
};

/// True when `p` is at, above or below a broken location (the root only when equal).
bool touches_broken(const std::string& p, const std::vector<std::string>& broken);

/// The findings as the public issue list (pointers and details, in order).
std::vector<Issue> to_issues(std::vector<Finding> findings);

/// Every semantic check of validate_scenario, into `p`.
void validate_into(const StationScenario& s, Problems& p);

// ---------------------------------------------------------------------------------------------
// Text and JSON Pointers.

/// A number as messages print it (up to 12 significant digits, no trailing zeros).
std::string fmt(double v);
inline std::string in_quotes(const std::string& s) { return "'" + s + "'"; }
inline std::string at_key(const std::string& parent, std::string_view key) {
  return parent + "/" + json_pointer_escape(key);
}
inline std::string at_index(const std::string& parent, std::size_t i) {
  return parent + "/" + std::to_string(i);
}
inline bool finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

// ---------------------------------------------------------------------------------------------
// Parameter groups: one field table per struct, declared next to the struct
// (control/param_range.hpp), drives parsing, writing and range checks; the scenario file spells
// each enumeration as the name table next to its enum does (control/enum_names.hpp). A struct's
// validate() checks nothing beyond its tables except VfhParams' window shape
// (vfh_window_cells_ok), which validation checks at the field, so validate() is not called here.

inline constexpr ParamRange kPositive = kPositiveRange;
inline constexpr ParamRange kNonNegative = kNonNegativeRange;
inline constexpr ParamRange kAny{};

/// A scenario file's message for a value outside `r`: "must be a finite number > 0", "must be an
/// integer in [2, 7200]", "must be a finite number" (unbounded).
std::string describe(const ParamRange& r, bool integer);

template <class T>
using Fields = std::span<const ParamField<T>>;

Fields<DriveParams> drive_fields();
Fields<SmcParams> smc_fields();
Fields<VfhParams> vfh_fields();
Fields<RepulsionParams> repulsion_fields();
Fields<GuidanceParams> guidance_fields();
Fields<RecoveryParams> recovery_fields();
Fields<LidarParams> lidar_fields();
Fields<GridParams> grid_fields();
Fields<SimParams> sim_fields();

}  // namespace agv::scenario_detail
