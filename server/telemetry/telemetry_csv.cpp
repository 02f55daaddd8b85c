#include "server/telemetry/telemetry_csv.hpp"

#include <charconv>
#include <cmath>
#include <string>

namespace agv {

namespace {

// Shortest round-trip representation; nothing for a non-finite value (a missing value in CSV).
void put_number(std::string& line, double v) {
  if (!std::isfinite(v)) return;
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, r.ptr);
}

}  // namespace

std::string telemetry_csv_header() {
  std::string h = "t_s,id,role";
  for (const SampleColumn& c : kSampleColumns) {
    h.push_back(',');
    h += c.name;
  }
  h.push_back('\n');
  return h;
}

void append_telemetry_csv_row(std::string& out, const SampleRow& row, std::string_view role) {
  const bool follower = role == "follower";
  put_number(out, row.t_s);
  out.push_back(',');
  out += row.vehicle_id;
  out.push_back(',');
  out += role;
  for (const SampleColumn& c : kSampleColumns) {
    out.push_back(',');
    if (c.follower_only && !follower) continue;
    if (c.number != nullptr) put_number(out, row.*c.number);
    if (c.maybe != nullptr && (row.*c.maybe).has_value()) put_number(out, *(row.*c.maybe));
    if (c.text != nullptr) out += row.*c.text;
  }
  out.push_back('\n');
}

SampleRow sample_of(const std::string& run_id, double t_s, const VehicleState& s) {
  SampleRow r;
  r.run_id = run_id;
  r.t_s = t_s;
  r.vehicle_id = s.id;
  r.x_m = s.pose.x;
  r.y_m = s.pose.y;
  r.theta_rad = s.pose.theta;
  r.v_mps = s.command.v_mps;
  r.omega_radps = s.command.omega_radps;
  r.wheel_right_radps = s.wheels.right_radps;
  r.wheel_left_radps = s.wheels.left_radps;
  r.vfh_target_rad = s.vfh_target_rad;
  r.vfh_steering_rad = s.vfh_steering_rad;
  r.repulsion_x = s.repulsion.x;
  r.repulsion_y = s.repulsion.y;
  r.repulsion_magnitude = s.repulsion_magnitude;
  r.formation_error_m = s.formation_error_m;
  r.slot_x_m = s.slot.x;
  r.slot_y_m = s.slot.y;
  r.nearest_obstacle_m = s.nearest_obstacle_m;
  r.mode = to_string(s.mode);
  return r;
}

void write_telemetry_csv_header(std::ostream& os) { os << telemetry_csv_header(); }

void write_telemetry_csv_rows(std::ostream& os, const Simulator& sim) {
  std::string line;
  line.reserve(256);
  for (const VehicleState& s : sim.vehicles()) {
    line.clear();
    append_telemetry_csv_row(line, sample_of("", sim.time(), s), to_string(s.role));
    os.write(line.data(), static_cast<std::streamsize>(line.size()));
  }
}

}  // namespace agv
