#pragma once
// The emulated MAVLink rover without its socket: its mode and arming, the setpoint it follows and
// how an ArduPilot / PX4 rover reads one, the mission it holds and drives (a plain pure pursuit),
// and the counters its --report shows. server/emulator/mavlink_vehicle.cpp speaks the protocol
// around it; docs/mavlink.md, "Rover emulator", describes both.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/geometry.hpp"
#include "control/kinematics.hpp"
#include "server/link/mavlink/mavlink.hpp"

namespace agv::emulator {

/// ArduPilot Rover modes (HEARTBEAT custom_mode).
constexpr std::uint32_t kRoverHold = 4, kRoverAuto = 10, kRoverGuided = 15;
// PX4 custom_mode: main mode in bits 16..23, sub mode in bits 24..31.
constexpr std::uint32_t kPx4Offboard = 6u << 16;                // main mode 6
constexpr std::uint32_t kPx4Hold = (4u << 16) | (3u << 24);     // AUTO.LOITER, PX4's rover "Hold"
constexpr std::uint32_t kPx4Mission = (4u << 16) | (4u << 24);  // AUTO.MISSION

// ArduPilot Rover in GUIDED: "the vehicle will stop after 3 seconds if no command is received".
constexpr double kArduSetpointTimeout_s = 3.0;
// PX4 offboard: the setpoint stream is the proof of life and must run at more than 2 Hz, so a gap
// over 0.5 s breaks it; OFFBOARD is accepted only after more than 1 s of unbroken stream.
constexpr double kPx4StreamGap_s = 0.5;
constexpr double kPx4StreamBeforeOffboard_s = 1.0;
constexpr double kPx4LossTimeout_s =
    1.0;  // COM_OF_LOSS_T default: no setpoint for this long → Hold

struct Rover {
  bool px4 = false;
  std::uint8_t sysid = 1;
  DriveParams drive;
  Pose2 pose;
  Twist applied;  // after saturation, what the kinematics integrate
  Twist target;   // from the last setpoint
  std::uint32_t mode = kRoverHold;
  bool armed = false;
  double last_sp_s = -1e9;
  double stream_start_s = -1e9;  // PX4: start of the current unbroken setpoint stream
  // report
  std::uint64_t setpoints = 0;
  std::map<std::string, std::uint64_t> command_longs;  // by MAV_CMD number
  std::uint64_t gcs_heartbeats = 0;
  std::map<std::string, std::uint64_t> states;  // relay: LOCAL_POSITION_NED by sender sysid
  nlohmann::json history = nlohmann::json::array();
  std::vector<mavlink::MissionItemInt> mission;  // the last accepted upload
  std::vector<mavlink::MissionItemInt> fence;    // the last accepted fence upload (kept, reported)
  std::uint64_t fences_received = 0;
  // EKF origin: where local NED (0, 0, 0) is; global mission items are placed from it
  std::optional<mavlink::GeoOrigin> origin;
  std::uint64_t origin_sets_taken = 0;    // SET_GPS_GLOBAL_ORIGIN taken (we had none)
  std::uint64_t origin_sets_ignored = 0;  // SET_GPS_GLOBAL_ORIGIN while we had one: kept ours
  std::uint64_t origin_requests = 0;      // MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN) received
  std::uint64_t missions_received = 0;
  std::map<std::string, std::uint64_t> mission_nacks;  // by MAV_MISSION_RESULT name, sent by us
  std::uint64_t mission_requests = 0;                  // MISSION_REQUEST_INT sent
  // AUTO: the route of the mission, driven with a pure pursuit
  std::vector<std::pair<std::uint16_t, Pose2>> route;  // (seq, ENU point) of its NAV_WAYPOINTs
  double mission_speed = 0.5;
  std::size_t leg = 0;  // index in route of the waypoint driven to
  Pose2 leg_start;      // where the current leg began
  bool mission_complete = false;
  std::vector<std::uint16_t> reached;

  bool in_auto() const { return px4 ? mode == kPx4Mission : mode == kRoverAuto; }
  /// A global NAV_WAYPOINT in our local frame (ENU), from the EKF origin; nullopt without one.
  std::optional<mavlink::Vec3> item_enu(const mavlink::MissionItemInt& it) const {
    if (!origin) return std::nullopt;
    return mavlink::global_item_enu(it, *origin);
  }
  /// Starts driving `mission` from the current pose: its route, its speed, no waypoint reached.
  void start_route();
  /// Pure pursuit along the legs; returns the twist and advances legs (seq of a reached waypoint).
  Twist pursue(std::vector<std::uint16_t>& just_reached);
  /// Appends the mode and arming at time t to the mode history.
  void record(double t);
  /// Whether the autopilot would drive now (armed, and a mode and a fresh enough setpoint for it).
  bool moving_allowed(double t) const;
  /// (v, ω) an autopilot would follow for this setpoint (ENU/FLU, ω CCW).
  Twist interpret(const mavlink::SetPositionTargetLocalNed& sp) const;
};

/// The mode as the report names it ("GUIDED", "OFFBOARD", ...; "MODE<n>" / "PX4:<n>" otherwise).
std::string mode_name(bool px4, std::uint32_t custom);

/// The last accepted mission: its items and the ENU points of its waypoints; null if none.
nlohmann::json mission_report(const Rover& r);
/// The last accepted fence: its items and their points in ENU from the origin; null if none.
nlohmann::json fence_report(const Rover& r);

}  // namespace agv::emulator
