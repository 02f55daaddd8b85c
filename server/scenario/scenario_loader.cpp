#include "server/scenario/scenario_loader.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>

#include "sim/world.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ---------------------------------------------------------------------------------------------
// Problems, with the bookkeeping that keeps one mistake from being reported twice.

/// A problem plus an optional second location it depends on (e.g. the other vehicle of an
/// overlap), so that it can be dropped when either location failed to parse.
struct Issue {
  std::string path;
  std::string message;
  std::string related;
};

struct Problems {
  std::vector<Issue> issues;
  /// Locations whose value could not be read (wrong type, missing): the struct holds a default
  /// there, so semantic checks touching them would report consequences, not causes.
  std::vector<std::string> broken;

  void add(std::string path, std::string message, std::string related = {}) {
    issues.push_back({std::move(path), std::move(message), std::move(related)});
  }
  /// A parse-level problem: also marks `path` as broken.
  void fail(const std::string& path, std::string message) {
    broken.push_back(path);
    add(path, std::move(message));
  }
  bool has_path(const std::string& path) const {
    return std::any_of(issues.begin(), issues.end(),
                       [&](const Issue& i) { return i.path == path; });
  }
};

bool starts_with_segment(const std::string& s, const std::string& prefix) {
  return s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0 &&
         s[prefix.size()] == '/';
}

/// True when `p` is at, above or below a broken location (the root only when equal).
bool touches_broken(const std::string& p, const std::vector<std::string>& broken) {
  if (p.empty()) return false;
  return std::any_of(broken.begin(), broken.end(), [&](const std::string& b) {
    return b == p || starts_with_segment(b, p) || starts_with_segment(p, b);
  });
}

std::string fmt(double v) {
  std::ostringstream o;
  o << std::setprecision(12) << v;
  return o.str();
}

std::string in_quotes(const std::string& s) { return "'" + s + "'"; }

std::string at_key(const std::string& parent, std::string_view key) {
  return parent + "/" + json_pointer_escape(key);
}
std::string at_index(const std::string& parent, std::size_t i) {
  return parent + "/" + std::to_string(i);
}

const char* kind(const json& j) { return j.type_name(); }

// ---------------------------------------------------------------------------------------------
// Value readers: report and return false on a wrong type; write `out` only on success.

bool read_number(const json& j, const std::string& path, Problems& p, double& out) {
  if (!j.is_number()) {
    p.fail(path, std::string("expected a number, got ") + kind(j));
    return false;
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {  // unreachable from text (the parser rejects 1e999), not from json
    p.fail(path, "must be a finite number");
    return false;
  }
  out = v;
  return true;
}

bool read_int(const json& j, const std::string& path, Problems& p, int& out) {
  if (!j.is_number_integer()) {
    p.fail(path, std::string("expected an integer, got ") +
                     (j.is_number_float() ? "a number with a fraction or exponent" : kind(j)));
    return false;
  }
  const bool fits = j.is_number_unsigned()
                        ? j.get<std::uint64_t>() <=
                              static_cast<std::uint64_t>(std::numeric_limits<int>::max())
                        : (j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                           j.get<std::int64_t>() <= std::numeric_limits<int>::max());
  if (!fits) {
    p.fail(path, "integer out of range");
    return false;
  }
  out = j.is_number_unsigned() ? static_cast<int>(j.get<std::uint64_t>())
                               : static_cast<int>(j.get<std::int64_t>());
  return true;
}

bool read_string(const json& j, const std::string& path, Problems& p, std::string& out) {
  if (!j.is_string()) {
    p.fail(path, std::string("expected a string, got ") + kind(j));
    return false;
  }
  out = j.get<std::string>();
  return true;
}

bool read_bool(const json& j, const std::string& path, Problems& p, bool& out) {
  if (!j.is_boolean()) {
    p.fail(path, std::string("expected a boolean, got ") + kind(j));
    return false;
  }
  out = j.get<bool>();
  return true;
}

bool read_seed(const json& j, const std::string& path, Problems& p, std::uint64_t& out) {
  if (j.is_number_unsigned()) {
    out = j.get<std::uint64_t>();
    return true;
  }
  if (j.is_number_integer() && j.get<std::int64_t>() >= 0) {
    out = static_cast<std::uint64_t>(j.get<std::int64_t>());
    return true;
  }
  if (j.is_number()) {
    p.fail(path, "must be a non-negative integer");
  } else {
    p.fail(path, std::string("expected a non-negative integer, got ") + kind(j));
  }
  return false;
}

bool read_array(const json& j, const std::string& path, Problems& p) {
  if (!j.is_array()) {
    p.fail(path, std::string("expected an array, got ") + kind(j));
    return false;
  }
  return true;
}

/// A fixed-size array of numbers ([x, y] or [x, y, theta]).
bool read_tuple(const json& j, const std::string& path, Problems& p, std::size_t n,
                const char* what, double* out) {
  if (!j.is_array() || j.size() != n) {
    p.fail(path, std::string("expected ") + what + ", got " +
                     (j.is_array() ? "an array of " + std::to_string(j.size()) : kind(j)));
    return false;
  }
  bool ok = true;
  std::vector<double> v(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) ok = read_number(j[i], at_index(path, i), p, v[i]) && ok;
  if (ok) std::copy(v.begin(), v.end(), out);
  return ok;
}

bool read_vec2(const json& j, const std::string& path, Problems& p, Vec2& out) {
  double v[2];
  if (!read_tuple(j, path, p, 2, "a point [x, y]", v)) return false;
  out = {v[0], v[1]};
  return true;
}

bool read_pose(const json& j, const std::string& path, Problems& p, Pose2& out) {
  double v[3];
  if (!read_tuple(j, path, p, 3, "a pose [x, y, theta_rad]", v)) return false;
  out = {v[0], v[1], v[2]};
  return true;
}

bool read_points(const json& j, const std::string& path, Problems& p, std::vector<Vec2>& out) {
  if (!read_array(j, path, p)) return false;
  std::vector<Vec2> pts(j.size());
  bool ok = true;
  for (std::size_t i = 0; i < j.size(); ++i) ok = read_vec2(j[i], at_index(path, i), p, pts[i]) && ok;
  if (ok) out = std::move(pts);
  return ok;
}

/// Checks that `j` is an object and reports every key not in `keys`.
bool read_object(const json& j, const std::string& path, Problems& p,
                 std::initializer_list<std::string_view> keys) {
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return false;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(keys.begin(), keys.end(), std::string_view(it.key())) == keys.end())
      p.add(at_key(path, it.key()), "unknown key " + in_quotes(it.key()));
  }
  return true;
}

const json* member(const json& obj, const char* key) {
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

/// A key that has no usable default: reported at the object, the key's own path marked broken.
const json* required(const json& obj, const std::string& path, const char* key, Problems& p) {
  const json* m = member(obj, key);
  if (m == nullptr) {
    p.broken.push_back(at_key(path, key));
    p.add(path, std::string("missing required key ") + in_quotes(key));
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Enumerations: spelled here, since the scenario file format is defined by this module.

template <class E>
struct EnumName {
  E value;
  const char* name;
};

constexpr EnumName<FormationShape> kShapeNames[] = {
    {FormationShape::triangle, "triangle"}, {FormationShape::line_abreast, "line_abreast"},
    {FormationShape::column, "column"},     {FormationShape::wedge, "wedge"},
    {FormationShape::diamond, "diamond"},   {FormationShape::custom, "custom"}};
constexpr EnumName<SlotAssignment> kAssignmentNames[] = {{SlotAssignment::fixed, "fixed"},
                                                         {SlotAssignment::optimal, "optimal"}};
constexpr EnumName<VfhVariant> kVariantNames[] = {
    {VfhVariant::matlab, "matlab"}, {VfhVariant::paper, "paper"}, {VfhVariant::classic, "classic"}};
constexpr EnumName<SwitchingLaw> kLawNames[] = {{SwitchingLaw::sign, "sign"},
                                                {SwitchingLaw::saturation, "saturation"}};
constexpr EnumName<VehicleSource> kSourceNames[] = {
    {VehicleSource::sim, "sim"}, {VehicleSource::mavlink, "mavlink"}, {VehicleSource::json, "json"}};
constexpr EnumName<Autopilot> kAutopilotNames[] = {{Autopilot::ardupilot, "ardupilot"}, {Autopilot::px4, "px4"}};
constexpr EnumName<RunMode> kModeNames[] = {{RunMode::control, "control"}, {RunMode::relay, "relay"}};

template <class E, std::size_t N>
const char* enum_name(const EnumName<E> (&table)[N], E v) {
  for (const auto& e : table)
    if (e.value == v) return e.name;
  return "?";
}

template <class E, std::size_t N>
bool read_enum(const json& j, const std::string& path, Problems& p, const char* what,
               const EnumName<E> (&table)[N], E& out) {
  std::string s;
  if (!read_string(j, path, p, s)) return false;
  for (const auto& e : table) {
    if (s == e.name) {
      out = e.value;
      return true;
    }
  }
  std::string expected;
  for (const auto& e : table) expected += (expected.empty() ? "" : ", ") + std::string(e.name);
  p.fail(path, std::string("unknown ") + what + " " + in_quotes(s) + " (expected one of: " +
                   expected + ")");
  return false;
}

// ---------------------------------------------------------------------------------------------
// Parameter groups: one table per struct drives parsing, writing and range checks.

struct Limit {
  double lo = -kInf;
  bool lo_open = false;
  double hi = kInf;
  bool hi_open = false;

  bool admits(double v) const {
    return std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string describe(bool integer) const {
    const std::string head = integer ? "must be an integer" : "must be a finite number";
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && has_hi)
      return head + " in " + (lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) +
             (hi_open ? ")" : "]");
    if (has_lo) return head + (lo_open ? " > " : " >= ") + fmt(lo);
    if (has_hi) return head + (hi_open ? " < " : " <= ") + fmt(hi);
    return head;
  }
};

constexpr Limit kPositive{0.0, true, kInf, false};
constexpr Limit kNonNegative{0.0, false, kInf, false};
constexpr Limit kNegative{-kInf, false, 0.0, true};
constexpr Limit kOpenUnit{0.0, true, 1.0, true};
constexpr Limit kAny{};

template <class T>
struct NumField {
  const char* name;
  double T::*real = nullptr;
  int T::*integer = nullptr;
  Limit limit{};
  bool T::*boolean = nullptr;
};

template <class T>
NumField<T> real(const char* name, double T::*m, Limit l) {
  return {name, m, nullptr, l};
}
template <class T>
NumField<T> integer(const char* name, int T::*m, Limit l) {
  return {name, nullptr, m, l};
}
template <class T>
NumField<T> boolean(const char* name, bool T::*m) {
  return {name, nullptr, nullptr, Limit{}, m};
}

const std::vector<NumField<DriveParams>>& drive_fields() {
  static const std::vector<NumField<DriveParams>> f = {
      real("wheel_radius_m", &DriveParams::wheel_radius_m, kPositive),
      real("track_m", &DriveParams::track_m, kPositive),
      real("max_speed_mps", &DriveParams::max_speed_mps, kPositive),
      real("min_turning_radius_m", &DriveParams::min_turning_radius_m, kPositive),
      real("max_wheel_speed_radps", &DriveParams::max_wheel_speed_radps, kNonNegative)};
  return f;
}
const std::vector<NumField<SmcParams>>& smc_fields() {
  static const std::vector<NumField<SmcParams>> f = {
      real("k1", &SmcParams::k1, kPositive),
      real("k2", &SmcParams::k2, kPositive),
      real("k_y", &SmcParams::k_y, kPositive),
      real("phi1_m", &SmcParams::phi1_m, kPositive),
      real("phi2_rad", &SmcParams::phi2_rad, kPositive),
      real("min_denominator", &SmcParams::min_denominator, kPositive)};
  return f;
}
const std::vector<NumField<VfhParams>>& vfh_fields() {
  static const std::vector<NumField<VfhParams>> f = {
      integer("sectors", &VfhParams::sectors, kPositive),
      real("distance_min_m", &VfhParams::distance_min_m, kNonNegative),
      real("distance_max_m", &VfhParams::distance_max_m, kPositive),
      real("robot_radius_m", &VfhParams::robot_radius_m, kNonNegative),
      real("safety_distance_m", &VfhParams::safety_distance_m, kNonNegative),
      real("min_turning_radius_m", &VfhParams::min_turning_radius_m, kNonNegative),
      real("target_weight", &VfhParams::target_weight, kNonNegative),
      real("current_weight", &VfhParams::current_weight, kNonNegative),
      real("previous_weight", &VfhParams::previous_weight, kNonNegative),
      real("threshold_low", &VfhParams::threshold_low, kNonNegative),
      real("threshold_high", &VfhParams::threshold_high, kNonNegative),
      real("narrow_opening_rad", &VfhParams::narrow_opening_rad, kPositive),
      real("paper_threshold", &VfhParams::paper_threshold, kNonNegative),
      integer("window_cells", &VfhParams::window_cells, kNonNegative)};
  return f;
}
const std::vector<NumField<RepulsionParams>>& repulsion_fields() {
  static const std::vector<NumField<RepulsionParams>> f = {
      real("r_in_m", &RepulsionParams::r_in_m, kPositive),
      real("r_out_m", &RepulsionParams::r_out_m, kPositive),
      real("k", &RepulsionParams::k, kNegative)};
  return f;
}
const std::vector<NumField<GuidanceParams>>& guidance_fields() {
  static const std::vector<NumField<GuidanceParams>> f = {
      real("lookahead_m", &GuidanceParams::lookahead_m, kPositive),
      real("goal_tolerance_m", &GuidanceParams::goal_tolerance_m, kPositive),
      real("stop_gain_per_s", &GuidanceParams::stop_gain_per_s, kPositive),
      real("formation_gain_per_s", &GuidanceParams::formation_gain_per_s, kPositive),
      real("repulsion_gain_mps", &GuidanceParams::repulsion_gain_mps, kNonNegative),
      real("capture_enter_m", &GuidanceParams::capture_enter_m, kPositive),
      real("capture_leave_m", &GuidanceParams::capture_leave_m, kPositive),
      real("slot_tolerance_m", &GuidanceParams::slot_tolerance_m, kPositive),
      real("hold_heading_tolerance_rad", &GuidanceParams::hold_heading_tolerance_rad, kPositive),
      real("turn_in_place_radps", &GuidanceParams::turn_in_place_radps, kPositive),
      real("min_speed_mps", &GuidanceParams::min_speed_mps, kNonNegative),
      real("follower_speed_margin", &GuidanceParams::follower_speed_margin, kPositive)};
  return f;
}
const std::vector<NumField<LidarParams>>& lidar_fields() {
  static const std::vector<NumField<LidarParams>> f = {
      integer("beams", &LidarParams::beams, kPositive),
      real("range_max_m", &LidarParams::range_max_m, kPositive),
      real("range_min_m", &LidarParams::range_min_m, kNonNegative),
      real("noise_stddev_m", &LidarParams::noise_stddev_m, kNonNegative),
      real("period_s", &LidarParams::period_s, kPositive),
      boolean("stagger", &LidarParams::stagger)};
  return f;
}
const std::vector<NumField<GridParams>>& grid_fields() {
  // Log-odds updates need a hit to raise and a miss to lower the probability.
  static const std::vector<NumField<GridParams>> f = {
      real("resolution_m", &GridParams::resolution_m, kPositive),
      real("prob_hit", &GridParams::prob_hit, Limit{0.5, true, 1.0, true}),
      real("prob_miss", &GridParams::prob_miss, Limit{0.0, true, 0.5, true}),
      real("clamp_min", &GridParams::clamp_min, kOpenUnit),
      real("clamp_max", &GridParams::clamp_max, kOpenUnit),
      real("occupied_threshold", &GridParams::occupied_threshold, kOpenUnit),
      real("octomap_sync_period_s", &GridParams::octomap_sync_period_s, kPositive),
      boolean("dedupe_per_scan", &GridParams::dedupe_per_scan),
      boolean("ray_templates", &GridParams::ray_templates)};
  return f;
}
const std::vector<NumField<SimParams>>& sim_fields() {
  static const std::vector<NumField<SimParams>> f = {
      real("control_period_s", &SimParams::control_period_s, kPositive),
      real("duration_s", &SimParams::duration_s, kPositive),
      real("settle_time_s", &SimParams::settle_time_s, kNonNegative)};
  return f;
}

template <class T>
void read_fields(const json& obj, const std::string& path, Problems& p,
                 const std::vector<NumField<T>>& fields, T& out) {
  for (const auto& f : fields) {
    const json* m = member(obj, f.name);
    if (m == nullptr) continue;
    if (f.boolean != nullptr) {
      bool v;
      if (read_bool(*m, at_key(path, f.name), p, v)) out.*f.boolean = v;
    } else if (f.real != nullptr) {
      double v;
      if (read_number(*m, at_key(path, f.name), p, v)) out.*f.real = v;
    } else {
      int v;
      if (read_int(*m, at_key(path, f.name), p, v)) out.*f.integer = v;
    }
  }
}

/// Unknown-key check over the table's names plus `extra`.
template <class T>
bool read_group_object(const json& j, const std::string& path, Problems& p,
                       const std::vector<NumField<T>>& fields, const char* extra = nullptr) {
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return false;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    const bool known =
        std::any_of(fields.begin(), fields.end(), [&](const NumField<T>& f) { return it.key() == f.name; }) ||
        (extra != nullptr && it.key() == extra);
    if (!known) p.add(at_key(path, it.key()), "unknown key " + in_quotes(it.key()));
  }
  return true;
}

template <class T>
void write_fields(json& out, const std::vector<NumField<T>>& fields, const T& v) {
  for (const auto& f : fields) {
    if (f.boolean != nullptr) {
      out[f.name] = v.*f.boolean;
    } else if (f.real != nullptr) {
      out[f.name] = v.*f.real;
    } else {
      out[f.name] = v.*f.integer;
    }
  }
}

template <class T>
void check_fields(const std::string& path, const std::vector<NumField<T>>& fields, const T& v,
                  Problems& p) {
  for (const auto& f : fields) {
    if (f.boolean != nullptr) continue;
    const double x = f.real != nullptr ? v.*f.real : static_cast<double>(v.*f.integer);
    if (!f.limit.admits(x)) p.add(at_key(path, f.name), f.limit.describe(f.integer != nullptr));
  }
}

/// The struct's own validate() messages, at the group path. A message that names a field our
/// table already flagged (or that failed to parse) is the same problem and is not repeated.
template <class T>
void add_struct_messages(const std::string& path, const std::vector<NumField<T>>& fields,
                         const std::vector<std::string>& messages, Problems& p) {
  auto flagged = [&](const std::string& token) {
    return std::any_of(fields.begin(), fields.end(), [&](const NumField<T>& f) {
      return token == f.name &&
             (p.has_path(at_key(path, f.name)) || touches_broken(at_key(path, f.name), p.broken));
    });
  };
  for (const auto& m : messages) {
    bool repeat = false;
    for (std::size_t i = 0; i < m.size() && !repeat;) {
      const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
      if (!word(m[i])) {
        ++i;
        continue;
      }
      std::size_t j = i;
      while (j < m.size() && word(m[j])) ++j;
      repeat = flagged(m.substr(i, j - i));
      i = j;
    }
    if (!repeat) p.add(path, m);
  }
}

// ---------------------------------------------------------------------------------------------
// Geometry for the placement checks: sim/world.hpp's, so that a scenario refused here is exactly
// one whose vehicles the simulator would see in contact at t = 0.

bool finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

/// Finite and non-empty; otherwise containment checks would only repeat the bounds' problem.
bool bounds_valid(const Bounds& b) {
  return std::isfinite(b.min_x_m) && std::isfinite(b.max_x_m) && std::isfinite(b.min_y_m) &&
         std::isfinite(b.max_y_m) && b.max_x_m > b.min_x_m && b.max_y_m > b.min_y_m;
}

std::string bounds_text(const Bounds& b) {
  return "x in [" + fmt(b.min_x_m) + ", " + fmt(b.max_x_m) + "], y in [" + fmt(b.min_y_m) + ", " +
         fmt(b.max_y_m) + "]";
}

// ---------------------------------------------------------------------------------------------
// Semantic validation.

void check_finite_point(Vec2 v, const std::string& path, Problems& p) {
  if (!finite(v)) p.add(path, "coordinates must be finite numbers");
}

void check_positive(double v, const std::string& path, Problems& p) {
  if (!kPositive.admits(v)) p.add(path, kPositive.describe(false));
}
void check_non_negative(double v, const std::string& path, Problems& p) {
  if (!kNonNegative.admits(v)) p.add(path, kNonNegative.describe(false));
}

void validate_world(const World& w, Problems& p, std::map<std::string, std::string>& ids) {
  const Bounds& b = w.bounds;
  const std::string bp = "/world/bounds";
  const std::pair<const char*, double> edges[] = {{"min_x_m", b.min_x_m}, {"min_y_m", b.min_y_m},
                                                  {"max_x_m", b.max_x_m}, {"max_y_m", b.max_y_m}};
  for (const auto& [name, v] : edges)
    if (!std::isfinite(v)) p.add(at_key(bp, name), kAny.describe(false));
  if (std::isfinite(b.min_x_m) && std::isfinite(b.max_x_m) && !(b.max_x_m > b.min_x_m))
    p.add(bp + "/max_x_m", "must be > min_x_m (" + fmt(b.min_x_m) + ")");
  if (std::isfinite(b.min_y_m) && std::isfinite(b.max_y_m) && !(b.max_y_m > b.min_y_m))
    p.add(bp + "/max_y_m", "must be > min_y_m (" + fmt(b.min_y_m) + ")");

  auto check_id = [&](const std::string& id, const std::string& path) {
    if (id.empty()) {
      p.add(at_key(path, "id"), "must be a non-empty string");
      return;
    }
    const auto [it, fresh] = ids.emplace(id, at_key(path, "id"));
    if (!fresh) p.add(at_key(path, "id"), "duplicate id " + in_quotes(id) + " (first used at " + it->second + ")", it->second);
  };

  for (std::size_t i = 0; i < w.obstacles.size(); ++i) {
    const std::string op = at_index("/world/obstacles", i);
    const StaticObstacle& o = w.obstacles[i];
    check_id(o.id, op);
    if (const auto* c = std::get_if<Circle>(&o.shape)) {
      check_finite_point(c->center, op + "/center", p);
      check_positive(c->radius_m, op + "/radius_m", p);
    } else if (const auto* poly = std::get_if<Polygon>(&o.shape)) {
      const auto& v = poly->vertices;
      for (std::size_t k = 0; k < v.size(); ++k) check_finite_point(v[k], at_index(op + "/vertices", k), p);
      if (v.size() < 3) {
        p.add(op + "/vertices", "a polygon needs at least 3 vertices, got " + std::to_string(v.size()));
      } else if (std::all_of(v.begin(), v.end(), [](Vec2 q) { return finite(q); }) &&
                 !(std::abs(polygon_area(v)) > 0.0)) {
        p.add(op + "/vertices", "polygon has zero area (all vertices on one line)");
      }
    } else {
      const auto& wall = std::get<Wall>(o.shape);
      check_finite_point(wall.a, op + "/from", p);
      check_finite_point(wall.b, op + "/to", p);
      if (finite(wall.a) && finite(wall.b) && !(norm(wall.b - wall.a) > 0.0))
        p.add(op, "wall has zero length ('from' equals 'to')");
      check_non_negative(wall.thickness_m, op + "/thickness_m", p);
    }
  }
  for (std::size_t i = 0; i < w.dynamic_obstacles.size(); ++i) {
    const std::string dp = at_index("/world/dynamic_obstacles", i);
    const DynamicObstacle& d = w.dynamic_obstacles[i];
    check_id(d.id, dp);
    check_positive(d.radius_m, dp + "/radius_m", p);
    if (d.path.empty()) p.add(dp + "/path", "must contain at least one point");
    for (std::size_t k = 0; k < d.path.size(); ++k) check_finite_point(d.path[k], at_index(dp + "/path", k), p);
    check_non_negative(d.speed_mps, dp + "/speed_mps", p);
    check_non_negative(d.start_time_s, dp + "/start_time_s", p);
  }
}

void validate_vehicles(const Scenario& s, Problems& p, std::map<std::string, std::string>& ids) {
  const auto& vs = s.vehicles;
  const Bounds& b = s.world.bounds;
  const bool bounds_ok = bounds_valid(b);
  if (vs.empty()) p.add("/vehicles", "must contain at least one vehicle");
  std::vector<bool> placed(vs.size(), false);  // finite pose and radius: geometry checks apply
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const std::string vp = at_index("/vehicles", i);
    const VehicleSpec& v = vs[i];
    if (v.id.empty()) {
      p.add(vp + "/id", "must be a non-empty string");
    } else {
      const auto [it, fresh] = ids.emplace(v.id, vp + "/id");
      if (!fresh) p.add(vp + "/id", "duplicate id " + in_quotes(v.id) + " (first used at " + it->second + ")", it->second);
    }
    check_positive(v.body_radius_m, vp + "/body_radius_m", p);
    const Pose2& q = v.initial_pose;
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.theta)) {
      p.add(vp + "/pose", "must be finite numbers");
      continue;
    }
    if (!kPositive.admits(v.body_radius_m)) continue;
    placed[i] = true;
    const double r = v.body_radius_m;
    if (bounds_ok && (q.x - r < b.min_x_m || q.x + r > b.max_x_m || q.y - r < b.min_y_m || q.y + r > b.max_y_m))
      p.add(vp + "/pose", "vehicle (body radius " + fmt(r) + " m) is outside the bounds (" + bounds_text(b) + ")",
            "/world/bounds");
    for (std::size_t k = 0; k < s.world.obstacles.size(); ++k) {
      const StaticObstacle& o = s.world.obstacles[k];
      // A polygon of fewer than 3 vertices is refused at its vertices; an overlap would echo it.
      const auto* poly = std::get_if<Polygon>(&o.shape);
      if (poly != nullptr && poly->vertices.size() < 3) continue;
      if (clearance(o.shape, q.position()) < r)
        p.add(vp + "/pose", "vehicle overlaps static obstacle " + in_quotes(o.id), at_index("/world/obstacles", k));
    }
    for (std::size_t k = 0; k < s.world.dynamic_obstacles.size(); ++k) {
      const DynamicObstacle& d = s.world.dynamic_obstacles[k];
      if (d.path.empty() || !finite(d.path.front())) continue;
      const double dist = norm(q.position() - d.path.front());
      if (dist < r + d.radius_m)
        p.add(vp + "/pose", "vehicle overlaps dynamic obstacle " + in_quotes(d.id) + " at its start point",
              at_index("/world/dynamic_obstacles", k));
    }
  }
  // Sources: a MAVLink vehicle is keyed by its system id, a JSON vehicle by its body name.
  std::map<int, std::size_t> system_ids;
  std::map<std::string, std::size_t> bodies;
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const std::string vp = at_index("/vehicles", i);
    const VehicleSpec& v = vs[i];
    if (v.source == VehicleSource::mavlink) {
      if (v.system_id < 1 || v.system_id > 255) {
        p.add(vp + "/system_id", "must be an integer 1..255 (the vehicle's MAVLink system id), got " +
                                     std::to_string(v.system_id));
      } else if (const auto [it, fresh] = system_ids.emplace(v.system_id, i); !fresh) {
        p.add(vp + "/system_id", "duplicate MAVLink system id " + std::to_string(v.system_id) + " (also at " +
                                     at_index("/vehicles", it->second) + "/system_id)",
              at_index("/vehicles", it->second) + "/system_id");
      }
    } else {
      if (v.system_id != 0)
        p.add(vp + "/system_id", std::string("only used with source 'mavlink' (source is '") +
                                     enum_name(kSourceNames, v.source) + "')", vp + "/source");
      if (v.autopilot != Autopilot::ardupilot)
        p.add(vp + "/autopilot", std::string("only used with source 'mavlink' (source is '") +
                                     enum_name(kSourceNames, v.source) + "')", vp + "/source");
      if (v.gps_origin)
        p.add(vp + "/gps_origin", std::string("only used with source 'mavlink' (source is '") +
                                      enum_name(kSourceNames, v.source) + "')", vp + "/source");
    }
    if (const auto& o = v.gps_origin) {
      // MAVLink carries the origin as int32 1e-7 deg and int32 mm.
      if (!(o->lat_deg >= -90.0 && o->lat_deg <= 90.0))
        p.add(vp + "/gps_origin/lat_deg", "must be a latitude in degrees, -90..90, got " + fmt(o->lat_deg));
      if (!(o->lon_deg >= -180.0 && o->lon_deg <= 180.0))
        p.add(vp + "/gps_origin/lon_deg", "must be a longitude in degrees, -180..180, got " + fmt(o->lon_deg));
      if (!(o->alt_m >= -2000.0 && o->alt_m <= 2000000.0))
        p.add(vp + "/gps_origin/alt_m", "must be an altitude above mean sea level in metres, -2000..2000000, got " +
                                            fmt(o->alt_m));
    }
    if (v.source == VehicleSource::json) {
      const std::string body = v.body.empty() ? v.id : v.body;
      if (body.empty()) continue;  // the empty id is reported above
      if (const auto [it, fresh] = bodies.emplace(body, i); !fresh)
        p.add(vp + "/body", "duplicate JSON body " + in_quotes(body) + " (also used by " +
                                at_index("/vehicles", it->second) + ")", at_index("/vehicles", it->second));
    } else if (!v.body.empty()) {
      p.add(vp + "/body", std::string("only used with source 'json' (source is '") +
                              enum_name(kSourceNames, v.source) + "')", vp + "/source");
    }
  }
  // Pairwise; O(N²) is 4950 pairs for 100 vehicles, negligible next to loading.
  for (std::size_t j = 1; j < vs.size(); ++j) {
    if (!placed[j]) continue;
    for (std::size_t i = 0; i < j; ++i) {
      if (!placed[i]) continue;
      const double dist = norm(vs[j].initial_pose.position() - vs[i].initial_pose.position());
      const double need = vs[i].body_radius_m + vs[j].body_radius_m;
      if (dist < need)
        p.add(at_index("/vehicles", j) + "/pose",
              "vehicle overlaps vehicle " + in_quotes(vs[i].id) + " (centre distance " + fmt(dist) +
                  " m < " + fmt(need) + " m, the sum of body radii)",
              at_index("/vehicles", i) + "/pose");
    }
  }
}

/// Vehicles reachable from index 0 along a_ij > 0 (j → i), breadth first.
std::vector<bool> reachable_from_leader(const std::vector<std::vector<double>>& a) {
  std::vector<bool> seen(a.size(), false);
  if (a.empty()) return seen;
  std::vector<std::size_t> queue{0};
  seen[0] = true;
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const std::size_t j = queue[q];
    for (std::size_t i = 0; i < a.size(); ++i) {
      if (!seen[i] && a[i][j] > 0.0) {
        seen[i] = true;
        queue.push_back(i);
      }
    }
  }
  return seen;
}

void validate_mission(const Scenario& s, Problems& p) {
  const MissionSpec& m = s.mission;
  auto vehicle_path = [&](const std::string& id) -> std::string {
    for (std::size_t i = 0; i < s.vehicles.size(); ++i)
      if (s.vehicles[i].id == id) return at_index("/vehicles", i) + "/id";
    return {};
  };
  if (m.leader.empty()) {
    p.add("/mission/leader", "must name a vehicle");
  } else if (vehicle_path(m.leader).empty()) {
    p.add("/mission/leader", "unknown vehicle id " + in_quotes(m.leader));
  }
  std::map<std::string, std::size_t> seen;
  for (std::size_t k = 0; k < m.followers.size(); ++k) {
    const std::string fp = at_index("/mission/followers", k);
    const std::string& id = m.followers[k];
    if (id.empty()) {
      p.add(fp, "must name a vehicle");
    } else if (vehicle_path(id).empty()) {
      p.add(fp, "unknown vehicle id " + in_quotes(id));
    } else if (id == m.leader) {
      p.add(fp, "the leader " + in_quotes(id) + " cannot also be a follower", "/mission/leader");
    }
    const auto [it, fresh] = seen.emplace(id, k);
    if (!fresh && !id.empty())
      p.add(fp, "duplicate follower " + in_quotes(id) + " (also at /mission/followers/" + std::to_string(it->second) + ")",
            at_index("/mission/followers", it->second));
  }

  // Formation.
  const FormationSpec& f = m.formation;
  check_positive(f.spacing_m, "/mission/formation/spacing_m", p);
  for (std::size_t k = 0; k < f.offsets.size(); ++k)
    check_finite_point(f.offsets[k], at_index("/mission/formation/offsets", k), p);
  if (f.shape == FormationShape::custom && f.offsets.size() != m.followers.size()) {
    p.add("/mission/formation/offsets",
          "a custom formation needs one offset per follower: " + std::to_string(m.followers.size()) +
              " followers, " + std::to_string(f.offsets.size()) + " offsets",
          "/mission/followers");
  } else if (f.shape != FormationShape::custom && !f.offsets.empty()) {
    p.add("/mission/formation/offsets", std::string("offsets are only used with shape 'custom' (shape is '") +
                                            enum_name(kShapeNames, f.shape) + "')",
          "/mission/formation/shape");
  }

  // Topology (empty = star).
  const auto& a = m.adjacency;
  const std::string tp = "/mission/topology/adjacency";
  if (!a.empty()) {
    const std::size_t n = 1 + m.followers.size();
    const std::string size = std::to_string(n) + "x" + std::to_string(n);
    const bool shaped = a.size() == n;
    bool rows_ok = true;
    if (!shaped)
      p.add(tp, "must be " + size + " over [leader, followers...], got " + std::to_string(a.size()) + " rows",
            "/mission/followers");
    for (std::size_t i = 0; shaped && i < a.size(); ++i) {
      if (a[i].size() != n) {
        rows_ok = false;
        p.add(at_index(tp, i), "row must have " + std::to_string(n) + " entries, got " + std::to_string(a[i].size()),
              "/mission/followers");
        continue;
      }
      for (std::size_t j = 0; j < n; ++j) {
        const std::string ep = at_index(at_index(tp, i), j);
        if (!kNonNegative.admits(a[i][j])) {
          rows_ok = false;
          p.add(ep, kNonNegative.describe(false));
        } else if (i == j && a[i][j] != 0.0) {
          p.add(ep, "must be 0 (a vehicle does not receive from itself)");
        } else if (i == 0 && a[i][j] != 0.0) {
          p.add(ep, "must be 0 (the leader's row: the leader receives from no one)");
        }
      }
    }
    if (shaped && rows_ok) {
      const std::vector<bool> seen_from_leader = reachable_from_leader(a);
      std::string missing;
      for (std::size_t i = 1; i < n; ++i)
        if (!seen_from_leader[i]) missing += (missing.empty() ? "" : ", ") + in_quotes(m.followers[i - 1]);
      if (!missing.empty())
        p.add("/mission/topology", "no spanning tree rooted at the leader " + in_quotes(m.leader) +
                                       ": not reachable from it: " + missing);
    }
  }

  if (m.mode == RunMode::relay && !vehicle_path(m.leader).empty()) {
    for (const VehicleSpec& v : s.vehicles)
      if (v.id == m.leader && v.source == VehicleSource::sim)
        p.add("/mission/mode", "relay mode needs an external leader (source 'mavlink' or 'json'); the leader " +
                                   in_quotes(m.leader) + " is simulated", vehicle_path(m.leader));
  }

  if (m.waypoints.empty()) p.add("/mission/waypoints", "must contain at least one waypoint");
  for (std::size_t k = 0; k < m.waypoints.size(); ++k) {
    const std::string wp = at_index("/mission/waypoints", k);
    if (!finite(m.waypoints[k])) {
      p.add(wp, "coordinates must be finite numbers");
    } else if (bounds_valid(s.world.bounds) && !s.world.bounds.contains(m.waypoints[k])) {
      p.add(wp, "waypoint is outside the bounds (" + bounds_text(s.world.bounds) + ")", "/world/bounds");
    }
  }
  if (!kPositive.admits(m.speed_mps)) {
    p.add("/mission/speed_mps", kPositive.describe(false));
  } else if (m.speed_mps > s.params.drive.max_speed_mps) {
    p.add("/mission/speed_mps", "must be <= max_speed_mps (" + fmt(s.params.drive.max_speed_mps) + ")",
          "/params/drive/max_speed_mps");
  }
}

void validate_params(const Parameters& q, Problems& p) {
  check_fields("/params/drive", drive_fields(), q.drive, p);
  check_fields("/params/smc", smc_fields(), q.smc, p);
  check_fields("/params/vfh", vfh_fields(), q.vfh, p);
  check_fields("/params/repulsion", repulsion_fields(), q.repulsion, p);
  check_fields("/params/guidance", guidance_fields(), q.guidance, p);
  check_fields("/params/lidar", lidar_fields(), q.lidar, p);
  check_fields("/params/grid", grid_fields(), q.grid, p);
  check_fields("/params/sim", sim_fields(), q.sim, p);

  // Orderings between fields of one group (reported on the second field).
  auto order = [&](bool ok_first, bool ok_second, bool holds, const std::string& path, const std::string& msg) {
    if (ok_first && ok_second && !holds) p.add(path, msg);
  };
  const auto& v = q.vfh;
  order(kNonNegative.admits(v.distance_min_m), kPositive.admits(v.distance_max_m),
        v.distance_max_m > v.distance_min_m, "/params/vfh/distance_max_m",
        "must be > distance_min_m (" + fmt(v.distance_min_m) + ")");
  order(kNonNegative.admits(v.threshold_low), kNonNegative.admits(v.threshold_high),
        v.threshold_high >= v.threshold_low, "/params/vfh/threshold_high",
        "must be >= threshold_low (" + fmt(v.threshold_low) + ")");
  const auto& r = q.repulsion;
  // Eq. (11) acts on 2·r_in <= d <= r_out: the interval must not be empty.
  order(kPositive.admits(r.r_in_m), kPositive.admits(r.r_out_m), r.r_out_m > 2.0 * r.r_in_m,
        "/params/repulsion/r_out_m", "must be > 2·r_in_m (" + fmt(2.0 * r.r_in_m) + ")");
  const auto& g = q.guidance;
  order(kPositive.admits(g.capture_enter_m), kPositive.admits(g.capture_leave_m),
        g.capture_leave_m >= g.capture_enter_m, "/params/guidance/capture_leave_m",
        "must be >= capture_enter_m (" + fmt(g.capture_enter_m) + ") for the hysteresis");
  const auto& l = q.lidar;
  order(kNonNegative.admits(l.range_min_m), kPositive.admits(l.range_max_m), l.range_max_m > l.range_min_m,
        "/params/lidar/range_max_m", "must be > range_min_m (" + fmt(l.range_min_m) + ")");
  const auto& gr = q.grid;
  order(kOpenUnit.admits(gr.clamp_min), kOpenUnit.admits(gr.clamp_max), gr.clamp_max > gr.clamp_min,
        "/params/grid/clamp_max", "must be > clamp_min (" + fmt(gr.clamp_min) + ")");

  // Each module's own validate(), which may know more than the tables above.
  add_struct_messages("/params/drive", drive_fields(), q.drive.validate(), p);
  add_struct_messages("/params/smc", smc_fields(), q.smc.validate(), p);
  add_struct_messages("/params/vfh", vfh_fields(), q.vfh.validate(), p);
  add_struct_messages("/params/repulsion", repulsion_fields(), q.repulsion.validate(), p);
  add_struct_messages("/params/guidance", guidance_fields(), q.guidance.validate(), p);
  add_struct_messages("/params/lidar", lidar_fields(), q.lidar.validate(), p);
  add_struct_messages("/params/grid", grid_fields(), q.grid.validate(), p);
  add_struct_messages("/params/sim", sim_fields(), q.sim.validate(), p);
}

void validate_into(const Scenario& s, Problems& p) {
  std::map<std::string, std::string> ids;  // one namespace: vehicles and obstacles
  validate_world(s.world, p, ids);
  validate_vehicles(s, p, ids);
  validate_mission(s, p);
  validate_params(s.params, p);
}

// ---------------------------------------------------------------------------------------------
// Parsing (overlay onto a base scenario).

void parse_bounds(const json& j, const std::string& path, Problems& p, Bounds& b) {
  if (!read_object(j, path, p, {"min_x_m", "min_y_m", "max_x_m", "max_y_m"})) return;
  const std::pair<const char*, double*> fields[] = {
      {"min_x_m", &b.min_x_m}, {"min_y_m", &b.min_y_m}, {"max_x_m", &b.max_x_m}, {"max_y_m", &b.max_y_m}};
  for (const auto& [name, out] : fields)
    if (const json* m = member(j, name)) read_number(*m, at_key(path, name), p, *out);
}

StaticObstacle parse_obstacle(const json& j, const std::string& path, std::size_t index, Problems& p) {
  StaticObstacle o;
  o.id = "obstacle-" + std::to_string(index);
  o.shape = Circle{};
  if (!j.is_object()) {
    p.fail(path, std::string("expected an object, got ") + kind(j));
    return o;
  }
  std::string type;
  const json* t = required(j, path, "type", p);
  if (t == nullptr || !read_string(*t, path + "/type", p, type)) {
    p.broken.push_back(path);  // shape unknown: nothing about this obstacle can be checked
    return o;
  }
  if (const json* id = member(j, "id")) read_string(*id, path + "/id", p, o.id);
  if (type == "circle") {
    read_object(j, path, p, {"id", "type", "center", "radius_m"});
    Circle c;
    if (const json* m = required(j, path, "center", p)) read_vec2(*m, path + "/center", p, c.center);
    if (const json* m = member(j, "radius_m")) read_number(*m, path + "/radius_m", p, c.radius_m);
    o.shape = c;
  } else if (type == "polygon") {
    read_object(j, path, p, {"id", "type", "vertices"});
    Polygon poly;
    if (const json* m = required(j, path, "vertices", p)) read_points(*m, path + "/vertices", p, poly.vertices);
    o.shape = std::move(poly);
  } else if (type == "wall") {
    read_object(j, path, p, {"id", "type", "from", "to", "thickness_m"});
    Wall w;
    if (const json* m = required(j, path, "from", p)) read_vec2(*m, path + "/from", p, w.a);
    if (const json* m = required(j, path, "to", p)) read_vec2(*m, path + "/to", p, w.b);
    if (const json* m = member(j, "thickness_m")) read_number(*m, path + "/thickness_m", p, w.thickness_m);
    o.shape = w;
  } else {
    p.fail(path + "/type", "unknown obstacle type " + in_quotes(type) + " (expected one of: circle, polygon, wall)");
    p.broken.push_back(path);
  }
  return o;
}

DynamicObstacle parse_dynamic(const json& j, const std::string& path, std::size_t index, Problems& p) {
  DynamicObstacle d;
  d.id = "dynamic-" + std::to_string(index);
  d.path = {Vec2{}};
  if (!read_object(j, path, p, {"id", "radius_m", "path", "speed_mps", "start_time_s", "loop"})) return d;
  if (const json* m = member(j, "id")) read_string(*m, path + "/id", p, d.id);
  if (const json* m = member(j, "radius_m")) read_number(*m, path + "/radius_m", p, d.radius_m);
  if (const json* m = required(j, path, "path", p)) read_points(*m, path + "/path", p, d.path);
  if (const json* m = member(j, "speed_mps")) read_number(*m, path + "/speed_mps", p, d.speed_mps);
  if (const json* m = member(j, "start_time_s")) read_number(*m, path + "/start_time_s", p, d.start_time_s);
  if (const json* m = member(j, "loop")) read_bool(*m, path + "/loop", p, d.loop);
  return d;
}

void parse_world(const json& j, Problems& p, World& w) {
  const std::string path = "/world";
  if (!read_object(j, path, p, {"bounds", "obstacles", "dynamic_obstacles"})) return;
  if (const json* m = member(j, "bounds")) parse_bounds(*m, path + "/bounds", p, w.bounds);
  if (const json* m = member(j, "obstacles"); m && read_array(*m, path + "/obstacles", p)) {
    w.obstacles.clear();
    for (std::size_t i = 0; i < m->size(); ++i)
      w.obstacles.push_back(parse_obstacle((*m)[i], at_index(path + "/obstacles", i), i, p));
  }
  if (const json* m = member(j, "dynamic_obstacles"); m && read_array(*m, path + "/dynamic_obstacles", p)) {
    w.dynamic_obstacles.clear();
    for (std::size_t i = 0; i < m->size(); ++i)
      w.dynamic_obstacles.push_back(parse_dynamic((*m)[i], at_index(path + "/dynamic_obstacles", i), i, p));
  }
}

/// {"lat_deg", "lon_deg", "alt_m"}: lat and lon required, alt 0 when left out; ranges checked in
/// validation.
void parse_gps_origin(const json& j, const std::string& path, Problems& p, std::optional<GpsOrigin>& out) {
  if (!read_object(j, path, p, {"lat_deg", "lon_deg", "alt_m"})) return;
  GpsOrigin o;
  bool ok = true;
  if (const json* m = required(j, path, "lat_deg", p)) ok = read_number(*m, path + "/lat_deg", p, o.lat_deg) && ok;
  else ok = false;
  if (const json* m = required(j, path, "lon_deg", p)) ok = read_number(*m, path + "/lon_deg", p, o.lon_deg) && ok;
  else ok = false;
  if (const json* m = member(j, "alt_m")) ok = read_number(*m, path + "/alt_m", p, o.alt_m) && ok;
  if (ok) out = o;
}

void parse_vehicles(const json& j, Problems& p, std::vector<VehicleSpec>& out) {
  const std::string path = "/vehicles";
  if (!read_array(j, path, p)) return;
  out.clear();
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string vp = at_index(path, i);
    VehicleSpec v;
    if (read_object(j[i], vp, p,
                    {"id", "pose", "body_radius_m", "source", "system_id", "body", "autopilot", "gps_origin"})) {
      if (const json* m = required(j[i], vp, "id", p)) read_string(*m, vp + "/id", p, v.id);
      if (const json* m = required(j[i], vp, "pose", p)) read_pose(*m, vp + "/pose", p, v.initial_pose);
      if (const json* m = member(j[i], "body_radius_m")) read_number(*m, vp + "/body_radius_m", p, v.body_radius_m);
      bool source_ok = true;
      if (const json* m = member(j[i], "source"))
        source_ok = read_enum(*m, vp + "/source", p, "vehicle source", kSourceNames, v.source);
      const json* sid = source_ok && v.source == VehicleSource::mavlink ? required(j[i], vp, "system_id", p)
                                                                        : member(j[i], "system_id");
      if (sid) read_int(*sid, vp + "/system_id", p, v.system_id);
      if (const json* m = member(j[i], "body")) {
        if (read_string(*m, vp + "/body", p, v.body) && v.body.empty())
          p.fail(vp + "/body", "must be a non-empty string (or left out: the id)");
      }
      if (const json* m = member(j[i], "autopilot"))
        read_enum(*m, vp + "/autopilot", p, "autopilot", kAutopilotNames, v.autopilot);
      if (const json* m = member(j[i], "gps_origin")) parse_gps_origin(*m, vp + "/gps_origin", p, v.gps_origin);
      if (!source_ok) p.broken.push_back(vp);  // source unknown: its dependent checks would only echo it
      // Canonical form: a JSON vehicle's body is spelled out (default: the id).
      if (v.source == VehicleSource::json && v.body.empty()) v.body = v.id;
    }
    out.push_back(std::move(v));
  }
}

void parse_formation(const json& j, const std::string& path, Problems& p, FormationSpec& f) {
  if (!read_object(j, path, p, {"shape", "spacing_m", "offsets", "assignment"})) return;
  if (const json* m = member(j, "shape")) read_enum(*m, path + "/shape", p, "formation shape", kShapeNames, f.shape);
  if (const json* m = member(j, "spacing_m")) read_number(*m, path + "/spacing_m", p, f.spacing_m);
  if (const json* m = member(j, "offsets")) read_points(*m, path + "/offsets", p, f.offsets);
  if (const json* m = member(j, "assignment"))
    read_enum(*m, path + "/assignment", p, "slot assignment", kAssignmentNames, f.assignment);
}

void parse_topology(const json& j, const std::string& path, Problems& p, MissionSpec& m) {
  if (!read_object(j, path, p, {"adjacency", "edges"})) return;
  const json* adj = member(j, "adjacency");
  const json* edges = member(j, "edges");
  if (adj != nullptr && edges != nullptr) {
    p.fail(path, "give either 'adjacency' or 'edges', not both");
    return;
  }
  if (adj != nullptr) {
    const std::string ap = path + "/adjacency";
    if (!read_array(*adj, ap, p)) return;
    std::vector<std::vector<double>> a(adj->size());
    bool ok = true;
    for (std::size_t i = 0; i < adj->size(); ++i) {
      const json& row = (*adj)[i];
      const std::string rp = at_index(ap, i);
      if (!read_array(row, rp, p)) {
        ok = false;
        continue;
      }
      a[i].assign(row.size(), 0.0);
      for (std::size_t k = 0; k < row.size(); ++k) ok = read_number(row[k], at_index(rp, k), p, a[i][k]) && ok;
    }
    if (ok) m.adjacency = std::move(a);
    return;
  }
  if (edges == nullptr) {
    m.adjacency.clear();  // {} = star
    return;
  }
  // Edges over [leader, followers...]: [from, to] means `to` receives from `from`.
  const std::string ep = path + "/edges";
  if (!read_array(*edges, ep, p)) return;
  std::vector<std::string> order{m.leader};
  order.insert(order.end(), m.followers.begin(), m.followers.end());
  auto index_of = [&](const std::string& id) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < order.size(); ++i)
      if (order[i] == id) return i;
    return std::nullopt;
  };
  std::vector<std::vector<double>> a(order.size(), std::vector<double>(order.size(), 0.0));
  bool ok = true;
  for (std::size_t k = 0; k < edges->size(); ++k) {
    const json& e = (*edges)[k];
    const std::string kp = at_index(ep, k);
    if (!e.is_array() || e.size() != 2 || !e[0].is_string() || !e[1].is_string()) {
      p.fail(kp, "expected an edge [from_id, to_id] of two vehicle ids");
      ok = false;
      continue;
    }
    const auto from = index_of(e[0].get<std::string>());
    const auto to = index_of(e[1].get<std::string>());
    if (!from) p.fail(kp + "/0", in_quotes(e[0].get<std::string>()) + " is not the leader or a follower");
    if (!to) p.fail(kp + "/1", in_quotes(e[1].get<std::string>()) + " is not the leader or a follower");
    if (!from || !to) {
      ok = false;
      continue;
    }
    if (*from == *to) {
      p.fail(kp, "a vehicle does not receive from itself");
      ok = false;
    } else if (*to == 0) {
      p.fail(kp + "/1", "the leader receives from no one");
      ok = false;
    } else {
      a[*to][*from] = 1.0;
    }
  }
  if (ok) m.adjacency = std::move(a);
}

void parse_mission(const json& j, bool have_base, const std::vector<VehicleSpec>& vehicles, Problems& p,
                   MissionSpec& m) {
  const std::string path = "/mission";
  if (!read_object(j, path, p, {"leader", "followers", "formation", "topology", "waypoints", "speed_mps", "mode"}))
    return;
  if (const json* v = member(j, "mode")) read_enum(*v, path + "/mode", p, "run mode", kModeNames, m.mode);
  if (const json* v = have_base && !m.leader.empty() ? member(j, "leader") : required(j, path, "leader", p))
    read_string(*v, path + "/leader", p, m.leader);
  if (const json* v = member(j, "followers"); v && read_array(*v, path + "/followers", p)) {
    std::vector<std::string> f(v->size());
    bool ok = true;
    for (std::size_t k = 0; k < v->size(); ++k) ok = read_string((*v)[k], at_index(path + "/followers", k), p, f[k]) && ok;
    if (ok) m.followers = std::move(f);
  } else if (v == nullptr && m.followers.empty()) {
    for (const auto& veh : vehicles)  // default: everyone else, in file order
      if (veh.id != m.leader) m.followers.push_back(veh.id);
  }
  if (const json* v = member(j, "formation")) parse_formation(*v, path + "/formation", p, m.formation);
  if (const json* v = member(j, "topology")) parse_topology(*v, path + "/topology", p, m);
  if (const json* v = have_base && !m.waypoints.empty() ? member(j, "waypoints") : required(j, path, "waypoints", p))
    read_points(*v, path + "/waypoints", p, m.waypoints);
  if (const json* v = member(j, "speed_mps")) read_number(*v, path + "/speed_mps", p, m.speed_mps);
}

void parse_params(const json& j, Problems& p, Parameters& q) {
  const std::string path = "/params";
  if (!read_object(j, path, p, {"drive", "smc", "vfh", "repulsion", "guidance", "lidar", "grid", "sim"})) return;
  if (const json* m = member(j, "drive"); m && read_group_object(*m, path + "/drive", p, drive_fields()))
    read_fields(*m, path + "/drive", p, drive_fields(), q.drive);
  if (const json* m = member(j, "smc"); m && read_group_object(*m, path + "/smc", p, smc_fields(), "law")) {
    read_fields(*m, path + "/smc", p, smc_fields(), q.smc);
    if (const json* e = member(*m, "law")) read_enum(*e, path + "/smc/law", p, "switching law", kLawNames, q.smc.law);
  }
  if (const json* m = member(j, "vfh"); m && read_group_object(*m, path + "/vfh", p, vfh_fields(), "variant")) {
    read_fields(*m, path + "/vfh", p, vfh_fields(), q.vfh);
    if (const json* e = member(*m, "variant"))
      read_enum(*e, path + "/vfh/variant", p, "VFH+ variant", kVariantNames, q.vfh.variant);
  }
  if (const json* m = member(j, "repulsion"); m && read_group_object(*m, path + "/repulsion", p, repulsion_fields()))
    read_fields(*m, path + "/repulsion", p, repulsion_fields(), q.repulsion);
  if (const json* m = member(j, "guidance"); m && read_group_object(*m, path + "/guidance", p, guidance_fields()))
    read_fields(*m, path + "/guidance", p, guidance_fields(), q.guidance);
  if (const json* m = member(j, "lidar"); m && read_group_object(*m, path + "/lidar", p, lidar_fields()))
    read_fields(*m, path + "/lidar", p, lidar_fields(), q.lidar);
  if (const json* m = member(j, "grid"); m && read_group_object(*m, path + "/grid", p, grid_fields()))
    read_fields(*m, path + "/grid", p, grid_fields(), q.grid);
  if (const json* m = member(j, "sim"); m && read_group_object(*m, path + "/sim", p, sim_fields()))
    read_fields(*m, path + "/sim", p, sim_fields(), q.sim);
}

void parse_root(const json& doc, bool have_base, Problems& p, Scenario& s) {
  if (!read_object(doc, "", p, {"name", "description", "seed", "world", "vehicles", "mission", "params"})) return;
  if (const json* m = member(doc, "name")) read_string(*m, "/name", p, s.name);
  if (const json* m = member(doc, "description")) read_string(*m, "/description", p, s.description);
  if (const json* m = member(doc, "seed")) read_seed(*m, "/seed", p, s.seed);
  if (const json* m = member(doc, "world")) parse_world(*m, p, s.world);
  if (const json* m = have_base && !s.vehicles.empty() ? member(doc, "vehicles") : required(doc, "", "vehicles", p))
    parse_vehicles(*m, p, s.vehicles);
  if (const json* m = member(doc, "mission")) {
    parse_mission(*m, have_base, s.vehicles, p, s.mission);
  } else if (!have_base || s.mission.leader.empty()) {
    p.broken.push_back("/mission");
    p.add("", "missing required key 'mission'");
  }
  if (const json* m = member(doc, "params")) parse_params(*m, p, s.params);
}

ScenarioLoad finish(Problems& p, Scenario s) {
  ScenarioLoad out;
  for (auto& i : p.issues) out.problems.push_back({std::move(i.path), std::move(i.message)});
  if (out.problems.empty()) out.scenario = std::move(s);
  return out;
}

/// Parse-level problems first, then semantic ones that do not merely echo a parse failure.
ScenarioLoad parse_and_validate(const json& doc, const Scenario* base, Problems& p) {
  Scenario s = base != nullptr ? *base : Scenario{};
  parse_root(doc, base != nullptr, p, s);
  Problems sem;
  validate_into(s, sem);
  for (auto& i : sem.issues) {
    if (touches_broken(i.path, p.broken) || (!i.related.empty() && touches_broken(i.related, p.broken))) continue;
    p.issues.push_back(std::move(i));
  }
  return finish(p, std::move(s));
}

std::pair<std::size_t, std::size_t> line_column(std::string_view text, std::size_t byte) {
  // nlohmann's `byte` counts the characters read, so the offending one is at byte - 1.
  const std::size_t pos = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < pos; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  return {line, pos - line_start + 1};
}

/// nlohmann's message without its "[json.exception...] parse error at line L, column C: " head.
std::string parse_error_detail(const std::string& what) {
  const auto col = what.find("column ");
  if (col != std::string::npos) {
    const auto colon = what.find(": ", col);
    if (colon != std::string::npos) return what.substr(colon + 2);
  }
  const auto bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

ScenarioLoad internal_error(const char* what) {
  ScenarioLoad out;
  out.problems.push_back({"", std::string("internal error while loading: ") + what});
  return out;
}

}  // namespace

std::string json_pointer_escape(std::string_view token) {
  std::string out;
  out.reserve(token.size());
  for (const char c : token) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

ScenarioLoad parse_scenario(std::string_view json_text, const Scenario* base) {
  try {
    Problems p;
    // Track where the parser is, to report duplicate keys and number overflow with a path.
    struct Frame {
      bool array = false;
      std::string path;
      std::size_t index = 0;
      std::string key;
      std::set<std::string> keys;
    };
    std::vector<Frame> stack;
    auto child_path = [&]() -> std::string {
      if (stack.empty()) return "";
      const Frame& f = stack.back();
      return f.array ? at_index(f.path, f.index) : at_key(f.path, f.key);
    };
    auto child_done = [&] {
      if (!stack.empty() && stack.back().array) ++stack.back().index;
    };
    const json::parser_callback_t callback = [&](int, json::parse_event_t event, json& parsed) {
      switch (event) {
        case json::parse_event_t::object_start:
          stack.push_back({false, child_path(), 0, {}, {}});
          break;
        case json::parse_event_t::array_start:
          stack.push_back({true, child_path(), 0, {}, {}});
          break;
        case json::parse_event_t::key: {
          Frame& f = stack.back();
          f.key = parsed.is_string() ? parsed.get<std::string>() : std::string{};
          if (!f.keys.insert(f.key).second) p.add(child_path(), "duplicate key " + in_quotes(f.key) + " (the last one wins)");
          break;
        }
        case json::parse_event_t::object_end:
        case json::parse_event_t::array_end:
          stack.pop_back();
          child_done();
          break;
        case json::parse_event_t::value:
          child_done();
          break;
      }
      return true;
    };
    json doc;
    try {
      doc = json::parse(json_text.begin(), json_text.end(), callback);
    } catch (const json::parse_error& e) {
      const auto [line, column] = line_column(json_text, e.byte);
      ScenarioLoad out;
      out.problems.push_back({"", "malformed JSON at line " + std::to_string(line) + ", column " +
                                      std::to_string(column) + ": " + parse_error_detail(e.what())});
      return out;
    } catch (const json::out_of_range& e) {
      // 1e999 and the like: nlohmann refuses to produce inf.
      const std::string what = e.what();
      const auto q = what.find('\'');
      ScenarioLoad out;
      out.problems.push_back({child_path(), "number is not a finite double" +
                                                (q == std::string::npos ? std::string() : ": " + what.substr(q))});
      return out;
    }
    return parse_and_validate(doc, base, p);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  } catch (...) {
    return internal_error("unknown exception");
  }
}

ScenarioLoad parse_scenario_json(const nlohmann::json& doc, const Scenario* base) {
  try {
    Problems p;
    return parse_and_validate(doc, base, p);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  } catch (...) {
    return internal_error("unknown exception");
  }
}

ScenarioLoad load_scenario_file(const std::string& path) {
  try {
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      ScenarioLoad out;
      out.problems.push_back({"", "cannot open " + path + ": " + std::strerror(errno != 0 ? errno : ENOENT)});
      return out;
    }
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) {
      ScenarioLoad out;
      out.problems.push_back({"", "cannot read " + path + ": " + std::strerror(errno != 0 ? errno : EIO)});
      return out;
    }
    return parse_scenario(text.str());
  } catch (const std::exception& e) {
    return internal_error(e.what());
  }
}

std::vector<ScenarioProblem> validate_scenario(const Scenario& s) {
  Problems p;
  validate_into(s, p);
  std::vector<ScenarioProblem> out;
  for (auto& i : p.issues) out.push_back({std::move(i.path), std::move(i.message)});
  return out;
}

namespace {
json point(Vec2 v) { return json::array({v.x, v.y}); }
json points(const std::vector<Vec2>& v) {
  json a = json::array();
  for (const Vec2& q : v) a.push_back(point(q));
  return a;
}
}  // namespace

json mission_to_json(const MissionSpec& m) {
  json adjacency = json::array();
  for (const auto& row : m.adjacency) adjacency.push_back(row);
  return {{"leader", m.leader},
          {"followers", m.followers},
          {"formation",
           {{"shape", enum_name(kShapeNames, m.formation.shape)},
            {"spacing_m", m.formation.spacing_m},
            {"offsets", points(m.formation.offsets)},
            {"assignment", enum_name(kAssignmentNames, m.formation.assignment)}}},
          {"topology", {{"adjacency", adjacency}}},
          {"waypoints", points(m.waypoints)},
          {"speed_mps", m.speed_mps},
          {"mode", enum_name(kModeNames, m.mode)}};
}

json scenario_to_json(const Scenario& s) {
  json obstacles = json::array();
  for (const StaticObstacle& o : s.world.obstacles) {
    if (const auto* c = std::get_if<Circle>(&o.shape)) {
      obstacles.push_back({{"id", o.id}, {"type", "circle"}, {"center", point(c->center)}, {"radius_m", c->radius_m}});
    } else if (const auto* poly = std::get_if<Polygon>(&o.shape)) {
      obstacles.push_back({{"id", o.id}, {"type", "polygon"}, {"vertices", points(poly->vertices)}});
    } else {
      const auto& w = std::get<Wall>(o.shape);
      obstacles.push_back(
          {{"id", o.id}, {"type", "wall"}, {"from", point(w.a)}, {"to", point(w.b)}, {"thickness_m", w.thickness_m}});
    }
  }
  json dynamic = json::array();
  for (const DynamicObstacle& d : s.world.dynamic_obstacles)
    dynamic.push_back({{"id", d.id},
                       {"radius_m", d.radius_m},
                       {"path", points(d.path)},
                       {"speed_mps", d.speed_mps},
                       {"start_time_s", d.start_time_s},
                       {"loop", d.loop}});
  json vehicles = json::array();
  for (const VehicleSpec& v : s.vehicles) {
    json jv = {{"id", v.id},
               {"pose", json::array({v.initial_pose.x, v.initial_pose.y, v.initial_pose.theta})},
               {"body_radius_m", v.body_radius_m},
               {"source", enum_name(kSourceNames, v.source)}};
    // The protocol keys only where they mean something (elsewhere the loader refuses them).
    if (v.source == VehicleSource::mavlink) {
      jv["system_id"] = v.system_id;
      jv["autopilot"] = enum_name(kAutopilotNames, v.autopilot);
      if (v.gps_origin)
        jv["gps_origin"] = {{"lat_deg", v.gps_origin->lat_deg}, {"lon_deg", v.gps_origin->lon_deg},
                            {"alt_m", v.gps_origin->alt_m}};
    }
    if (v.source == VehicleSource::json) jv["body"] = v.body.empty() ? v.id : v.body;
    vehicles.push_back(std::move(jv));
  }

  const Bounds& b = s.world.bounds;
  json params = json::object();
  write_fields(params["drive"], drive_fields(), s.params.drive);
  write_fields(params["smc"], smc_fields(), s.params.smc);
  params["smc"]["law"] = enum_name(kLawNames, s.params.smc.law);
  write_fields(params["vfh"], vfh_fields(), s.params.vfh);
  params["vfh"]["variant"] = enum_name(kVariantNames, s.params.vfh.variant);
  write_fields(params["repulsion"], repulsion_fields(), s.params.repulsion);
  write_fields(params["guidance"], guidance_fields(), s.params.guidance);
  write_fields(params["lidar"], lidar_fields(), s.params.lidar);
  write_fields(params["grid"], grid_fields(), s.params.grid);
  write_fields(params["sim"], sim_fields(), s.params.sim);

  return {{"name", s.name},
          {"description", s.description},
          {"seed", s.seed},
          {"world",
           {{"bounds", {{"min_x_m", b.min_x_m}, {"min_y_m", b.min_y_m}, {"max_x_m", b.max_x_m}, {"max_y_m", b.max_y_m}}},
            {"obstacles", obstacles},
            {"dynamic_obstacles", dynamic}}},
          {"vehicles", vehicles},
          {"mission", mission_to_json(s.mission)},
          {"params", params}};
}

std::string format_problems(const std::vector<ScenarioProblem>& problems) {
  std::string out;
  for (const auto& p : problems) out += (p.path.empty() ? std::string("(root)") : p.path) + ": " + p.message + "\n";
  return out;
}

ScenarioLoad apply_mission_json(const Scenario& base, const nlohmann::json& mission) {
  try {
    return parse_scenario_json(json{{"mission", mission}}, &base);
  } catch (const std::exception& e) {
    return internal_error(e.what());
  }
}

}  // namespace agv
