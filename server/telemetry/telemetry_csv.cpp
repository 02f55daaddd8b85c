#include "server/telemetry/telemetry_csv.hpp"

#include <charconv>
#include <cmath>
#include <string>

namespace agv {

namespace {
// Shortest round-trip representation; empty for NaN (a missing value in CSV).
void put(std::string& line, double v) {
  if (std::isfinite(v)) {
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, v);
    line.append(buf, r.ptr);
  }
  line.push_back(',');
}
}  // namespace

void write_telemetry_csv_header(std::ostream& os) {
  os << "t_s,id,role,x_m,y_m,theta_rad,v_mps,omega_radps,wheel_right_radps,wheel_left_radps,"
        "vfh_target_rad,vfh_steering_rad,repulsion_x,repulsion_y,repulsion_magnitude,"
        "formation_error_m,slot_x_m,slot_y_m,nearest_obstacle_m,mode\n";
}

void write_telemetry_csv_rows(std::ostream& os, const Simulator& sim) {
  std::string line;
  line.reserve(256);
  for (const VehicleState& s : sim.vehicles()) {
    line.clear();
    put(line, sim.time());
    line += s.id;
    line.push_back(',');
    line += to_string(s.role);
    line.push_back(',');
    put(line, s.pose.x);
    put(line, s.pose.y);
    put(line, s.pose.theta);
    put(line, s.command.v_mps);
    put(line, s.command.omega_radps);
    put(line, s.wheels.right_radps);
    put(line, s.wheels.left_radps);
    put(line, s.vfh_target_rad);
    put(line, s.vfh_steering_rad ? *s.vfh_steering_rad : std::nan(""));
    put(line, s.repulsion.x);
    put(line, s.repulsion.y);
    put(line, s.repulsion_magnitude);
    put(line, s.formation_error_m);
    put(line, s.role == VehicleRole::follower ? s.slot.x : std::nan(""));
    put(line, s.role == VehicleRole::follower ? s.slot.y : std::nan(""));
    put(line, s.nearest_obstacle_m);
    line += to_string(s.mode);
    line.push_back('\n');
    os.write(line.data(), static_cast<std::streamsize>(line.size()));
  }
}

}  // namespace agv
