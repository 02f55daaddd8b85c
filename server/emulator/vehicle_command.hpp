#pragma once
// `agv-station vehicle`: emulates real vehicles over UDP with the simulator's kinematics, so that
// formations over UDP can be tested and demonstrated without hardware.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/geometry.hpp"
#include "control/kinematics.hpp"
#include "server/scenario/station_scenario.hpp"
#include "sim/scenario.hpp"

namespace agv {

struct VehicleOptions {
  VehicleSource protocol = VehicleSource::mavlink;  ///< mavlink | json
  std::vector<std::string> ids;                     ///< one vehicle; several only with json --mocap
  std::string gcs;           ///< HOST:PORT of the station ("" = 127.0.0.1:14550 / :14560)
  std::vector<Pose2> poses;  ///< start pose per id (x, y, theta; ENU); missing = origin
  int system_id = 0;         ///< mavlink: 0 = the number at the end of the id (agv2 → 2)
  Autopilot autopilot = Autopilot::ardupilot;
  double rate_hz = 50.0;    ///< pose stream rate
  double duration_s = 0.0;  ///< 0 = until SIGINT / SIGTERM
  /// json: one motion-capture socket streams the poses of every id in one packet; each vehicle
  /// still sends heartbeats and takes cmd_vel on its own socket.
  bool mocap = false;
  /// On exit, a JSON report: per vehicle the final pose, commands received, states forwarded to
  /// it (relay) counted by sender, mode/armed history (mavlink). Tests read it.
  std::string report_path;
  DriveParams drive{};
  /// mavlink: the EKF origin the emulated autopilot reports (GPS_GLOBAL_ORIGIN); default ArduPilot
  /// SITL's home (CMAC, Canberra). nullopt (--origin none): no origin until the station sets one
  /// with SET_GPS_GLOBAL_ORIGIN, as an indoor vehicle without GPS.
  std::optional<GpsOrigin> origin = GpsOrigin{-35.363261, 149.165230, 584.0};
};

/// Runs until the duration elapses or SIGINT/SIGTERM; 0 on a clean exit, 2 on bad options.
int run_vehicle(const VehicleOptions& options);
int run_mavlink_vehicle(const VehicleOptions& options);  ///< server/emulator/mavlink_vehicle.cpp
int run_json_vehicle(const VehicleOptions& options);     ///< server/emulator/json_vehicle.cpp

/// The emulators' SIGINT/SIGTERM: while one exists, either signal sets requested() (the previous
/// handlers come back when it goes). One at a time per process.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  static bool requested();

 private:
  void (*old_int_)(int);
  void (*old_term_)(int);
};

/// Writes an emulator's --report (pretty JSON); 0, or 1 with the reason on stderr.
int write_vehicle_report(const std::string& path, const nlohmann::json& report);

}  // namespace agv
