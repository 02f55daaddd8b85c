#pragma once
// VFH+ obstacle avoidance (paper §4.3) in three variants behind one pipeline. Every variant
// returns all stage histograms and the chosen direction, or none when no direction is free.
//   matlab  - MATLAB Navigation Toolbox controllerVFH semantics, exactly (the golden cases in
//             tests/data/vfh-golden/; "MATLAB rule N" in this code is item N of that folder's
//             README, "Semantics the cases pin down")
//   paper   - Steps 1-4 of §4.3 as printed, certainty values read from the grid
//   classic - Ulrich & Borenstein 1998 on the grid's active window
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"
#include "control/grid_view.hpp"
#include "control/param_range.hpp"

namespace agv {

enum class VfhVariant { matlab, paper, classic };
inline constexpr EnumName<VfhVariant> kVfhVariantNames[] = {
    {VfhVariant::matlab, "matlab"}, {VfhVariant::paper, "paper"}, {VfhVariant::classic, "classic"}};

const char* to_string(VfhVariant v);
std::optional<VfhVariant> parse_vfh_variant(const std::string& s);

/// Parameters. Defaults: the paper's Table 2 where it gives a value, MATLAB's controllerVFH
/// defaults otherwise (named per field).
struct VfhParams {
  VfhVariant variant = VfhVariant::matlab;
  int sectors = 360;             ///< NumAngularSectors; paper Table 2: f = 1°
  double distance_min_m = 0.05;  ///< DistanceLimits(1), MATLAB default
  double distance_max_m = 4.0;   ///< DistanceLimits(2) = lidar range L, Table 2
  double robot_radius_m =
      0.22;  ///< RobotRadius: the vfh-golden "paper" family (TurtleBot3 Waffle footprint)
  double safety_distance_m = 0.01;    ///< SafetyDistance d_safe, Table 2
  double min_turning_radius_m = 0.1;  ///< MinTurningRadius, Table 4
  double target_weight = 7.0;         ///< μ1, Table 2
  double current_weight = 2.0;        ///< μ2, Table 2
  double previous_weight = 2.0;       ///< μ3, Table 2
  double threshold_low = 3.0;         ///< HistogramThresholds(1), MATLAB default
  double threshold_high = 10.0;       ///< HistogramThresholds(2), MATLAB default
  double narrow_opening_rad = 0.8;    ///< NarrowOpeningThreshold, MATLAB default
  // paper / classic variants (grid based)
  double paper_threshold = 0.0;  ///< M in Step 3; 0 = derive (see vfh.cpp)
  int window_cells = 0;          ///< active window edge, cells; 0 = 2·D_max/res + 1

  static constexpr int kMaxSectors = 7200;      ///< array bound on sectors (0.05° sectors)
  static constexpr int kMaxWindowCells = 4001;  ///< array bound on window_cells

  /// Empty when valid; otherwise one message per field out of its range, ordering broken, or
  /// window_cells not of the active window's shape (vfh_window_cells_ok).
  std::vector<std::string> validate() const;
  /// M actually used by the paper variant: paper_threshold, or 0.75·D_max² when it is 0.
  double paper_threshold_value() const;
};

/// Every numeric field of VfhParams with its range, in the order of a scenario file's "vfh"
/// object (the variant is an enumeration, kVfhVariantNames). What breaks outside them:
///   sectors < 2: no second midpoint to measure the sector width by (at most kMaxSectors);
///   distance_max_m = 0: every kept reading weighs D_max − r = 0 (and the classic variant's
///     derived window has zero width), so no obstacle is ever seen;
///   narrow_opening_rad = 0: every valley is wide and its borders coincide.
/// Negative radii, weights and thresholds have no meaning; 0 is admitted for each.
inline constexpr ParamField<VfhParams> kVfhFields[] = {
    {.name = "sectors",
     .integer = &VfhParams::sectors,
     .range = {2.0, false, VfhParams::kMaxSectors, false}},
    {.name = "distance_min_m", .real = &VfhParams::distance_min_m, .range = kNonNegativeRange},
    {.name = "distance_max_m", .real = &VfhParams::distance_max_m, .range = kPositiveRange},
    {.name = "robot_radius_m", .real = &VfhParams::robot_radius_m, .range = kNonNegativeRange},
    {.name = "safety_distance_m",
     .real = &VfhParams::safety_distance_m,
     .range = kNonNegativeRange},
    {.name = "min_turning_radius_m",
     .real = &VfhParams::min_turning_radius_m,
     .range = kNonNegativeRange},
    {.name = "target_weight", .real = &VfhParams::target_weight, .range = kNonNegativeRange},
    {.name = "current_weight", .real = &VfhParams::current_weight, .range = kNonNegativeRange},
    {.name = "previous_weight", .real = &VfhParams::previous_weight, .range = kNonNegativeRange},
    {.name = "threshold_low", .real = &VfhParams::threshold_low, .range = kNonNegativeRange},
    {.name = "threshold_high", .real = &VfhParams::threshold_high, .range = kNonNegativeRange},
    {.name = "narrow_opening_rad", .real = &VfhParams::narrow_opening_rad, .range = kPositiveRange},
    {.name = "paper_threshold",
     .real = &VfhParams::paper_threshold,
     .range = kNonNegativeRange,
     .note = "(0 = derived)"},
    {.name = "window_cells",
     .integer = &VfhParams::window_cells,
     .range = kNonNegativeRange,
     .limit = {0.0, false, VfhParams::kMaxWindowCells, false},
     .note = "(0 = derived)"}};

/// Orderings between VfhParams fields. distance_max_m > distance_min_m: with equal limits only
/// readings at r = D_max are kept and each weighs D_max − r = 0. Equal thresholds are admitted
/// (no hysteresis band).
inline constexpr ParamOrder<VfhParams> kVfhOrders[] = {{.first = "distance_min_m",
                                                        .first_member = &VfhParams::distance_min_m,
                                                        .second = "distance_max_m",
                                                        .second_member = &VfhParams::distance_max_m,
                                                        .strict = true},
                                                       {.first = "threshold_low",
                                                        .first_member = &VfhParams::threshold_low,
                                                        .second = "threshold_high",
                                                        .second_member = &VfhParams::threshold_high,
                                                        .strict = false}};

/// The classic variant's active window is centred on the vehicle's cell: an odd edge of at least
/// 3 cells (one cell has no extent, d_max = 0 divides by zero), or 0 for the derived edge.
constexpr bool vfh_window_cells_ok(int cells) {
  return cells == 0 || (cells >= 3 && cells % 2 == 1);
}
inline constexpr const char* kVfhWindowCellsRule = "must be 0 (derived) or odd and >= 3";

/// One call's input. Ranges/angles are the lidar scan in the robot frame (0 ahead, CCW positive);
/// NaN range = no return; if the spans differ in length the extra entries are ignored. The grid
/// and pose are read by the `paper` and `classic` variants.
struct VfhInput {
  std::span<const double> ranges;
  std::span<const double> angles;
  double target_rad = 0.0;  ///< desired direction, robot frame
  Pose2 pose{};             ///< vehicle pose in the world (grid variants)
  GridView grid{};          ///< shared certainty grid (grid variants)
};

struct VfhResult {
  std::optional<double> steering_rad;  ///< chosen direction, robot frame; empty = none free
  std::vector<double> polar;           ///< polar obstacle density per sector
  std::vector<std::uint8_t> binary;    ///< 1 = blocked, after hysteresis
  std::vector<std::uint8_t> masked;    ///< 1 = blocked, after the turning-circle mask
};

/// Sector midpoints in radians, [-pi, pi) index order, MATLAB's layout (see vfh-MATLAB rule 6).
std::vector<double> vfh_sector_angles(int sectors);

/// Occupied-cell certainty above which a classic-variant cell can block a turning circle.
inline constexpr double kClassicOccupied = 0.5;

/// The stateful controller of one vehicle: keeps the previous binary histogram (hysteresis) and
/// the previous direction, like one MATLAB controllerVFH object.
class Vfh {
 public:
  /// Throws std::invalid_argument when params.validate() reports errors.
  explicit Vfh(const VfhParams& params);
  /// Runs the pipeline once. Results are written into `out` (reused buffers, no allocation after
  /// the first call).
  void step(const VfhInput& in, VfhResult& out);
  VfhResult step(const VfhInput& in) {
    VfhResult r;
    step(in, r);
    return r;
  }
  void reset();
  const VfhParams& params() const { return params_; }
  const std::vector<double>& sector_angles() const { return sector_angles_; }

 private:
  VfhParams params_;
  std::vector<double> sector_angles_;
  std::vector<std::uint8_t> previous_binary_;
  double previous_direction_ = 0.0;
  // scratch buffers owned by the implementation
  std::vector<double> scratch_r_, scratch_t_;  // kept readings (range, wrapped angle)
  std::size_t kept_ = 0;
  std::vector<double> candidates_, costs_, narrow_, wide_right_;
  std::vector<double> paper_dist_;
  std::vector<long> paper_reading_;
  double half_span_ = 0.0;           // d = π − π/N, the last midpoint
  double index_scale_ = 0.0;         // (N − 1)/2
  double index_per_rad_ = 0.0;       // (N − 1)/(2d): sector indices per radian
  double angular_difference_ = 0.0;  // |m_1 − m_0|, MATLAB's AngularDifference
  double asin_max_ = 0.0;            // asin(1 − eps)

  void step_matlab(const VfhInput& in, VfhResult& out);
  void step_paper(const VfhInput& in, VfhResult& out);
  void step_classic(const VfhInput& in, VfhResult& out);
  void keep_readings(const VfhInput& in);
  void hysteresis(VfhResult& out) const;
  void turning_mask(VfhResult& out) const;
  double cost(double c, double target) const;
  double smallest_within(double best_cost, double tolerance) const;
  std::optional<double> select_matlab(double target, const VfhResult& out);
  bool direction_free_matlab(double c, const VfhResult& out) const;
  std::optional<double> select_classic(double target, const VfhResult& out);
  double paper_sector_centre(int l) const;
  void add_circular(double lo, double hi, double w, VfhResult& out) const;
  int first_sector_at_or_above(double x) const;  ///< smallest k with m_k ≥ x (N if none)
  int first_sector_above(double x) const;        ///< smallest k with m_k > x (N if none)
};

}  // namespace agv
