#pragma once
// One vehicle's state at one recorded step (SampleRow) and the one list of its recorded
// quantities (kSampleColumns). That list is the column order and the names of the samples table
// (server/store), of the telemetry CSV written by `agv-station simulate` and GET
// /runs/{id}/telemetry, and the keys of its JSON: a new quantity is added here and in SampleRow,
// and every one of them follows.
#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace agv {

/// One vehicle's state at one recorded step; also the row type of the samples table.
struct SampleRow {
  std::string run_id;
  double t_s = 0.0;  ///< simulation time since run start
  std::string vehicle_id;
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;            ///< pose (world frame, CCW from x)
  double v_mps = 0.0, omega_radps = 0.0;                   ///< command applied over the step
  double wheel_right_radps = 0.0, wheel_left_radps = 0.0;  ///< wheel speeds of that command
  double vfh_target_rad = 0.0;                             ///< VFH+ target direction, robot frame
  std::optional<double> vfh_steering_rad;                  ///< nullopt: VFH+ found no free sector
  double repulsion_x = 0.0, repulsion_y = 0.0,
         repulsion_magnitude = 0.0;       ///< repulsion u_c from the neighbours
  double formation_error_m = 0.0;         ///< |slot − position| for followers, 0 for the leader
  double slot_x_m = 0.0, slot_y_m = 0.0;  ///< a follower's slot (world)
  double nearest_obstacle_m = 0.0;        ///< body surface to the nearest obstacle surface
  std::string mode;                       ///< guidance mode (to_string(GuidanceMode))
  bool operator==(const SampleRow&) const = default;
};

/// One recorded quantity of a SampleRow. Exactly one member pointer is set.
struct SampleColumn {
  std::string_view name;                              ///< SQL column, CSV header, JSON key
  double SampleRow::*number = nullptr;                ///< a number
  std::optional<double> SampleRow::*maybe = nullptr;  ///< a number or nothing (SQL NULL)
  std::string SampleRow::*text = nullptr;             ///< a name
  bool follower_only = false;  ///< shown only for a follower (empty in CSV, null in JSON)
};

/// The quantities after the row's keys (run_id, t_s, vehicle_id; the CSV and JSON add the
/// vehicle's role after its id), in their order.
inline constexpr std::array<SampleColumn, 17> kSampleColumns{{
    {"x_m", &SampleRow::x_m},
    {"y_m", &SampleRow::y_m},
    {"theta_rad", &SampleRow::theta_rad},
    {"v_mps", &SampleRow::v_mps},
    {"omega_radps", &SampleRow::omega_radps},
    {"wheel_right_radps", &SampleRow::wheel_right_radps},
    {"wheel_left_radps", &SampleRow::wheel_left_radps},
    {"vfh_target_rad", &SampleRow::vfh_target_rad},
    {"vfh_steering_rad", nullptr, &SampleRow::vfh_steering_rad},
    {"repulsion_x", &SampleRow::repulsion_x},
    {"repulsion_y", &SampleRow::repulsion_y},
    {"repulsion_magnitude", &SampleRow::repulsion_magnitude},
    {"formation_error_m", &SampleRow::formation_error_m},
    {"slot_x_m", &SampleRow::slot_x_m, nullptr, nullptr, true},
    {"slot_y_m", &SampleRow::slot_y_m, nullptr, nullptr, true},
    {"nearest_obstacle_m", &SampleRow::nearest_obstacle_m},
    {"mode", nullptr, nullptr, &SampleRow::mode},
}};

/// "t_s,id,role,x_m,...,mode\n": the telemetry CSV's header row.
std::string telemetry_csv_header();
/// One CSV line in the header's columns. Numbers in their shortest round-trip form; an absent
/// or non-finite number, and a non-follower's slot, are empty fields.
void append_telemetry_csv_row(std::string& out, const SampleRow& row, std::string_view role);

}  // namespace agv
