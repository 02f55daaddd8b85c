#pragma once
// The pure conversions MavlinkSource makes between MAVLink messages and the Fleet's terms: a
// HEARTBEAT as a detail text, LOCAL_POSITION_NED + ATTITUDE or ODOMETRY as an ENU pose, a pose as
// the relay's LOCAL_POSITION_NED + ATTITUDE, the DO_SET_MODE command, parser counters as text and
// EKF origins. No socket, no state: the source's per-vehicle logic is in mavlink_source.cpp.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "server/link/fleet.hpp"
#include "server/link/mavlink/mavlink.hpp"

namespace agv {

/// The HEARTBEAT comes from PX4 (else ArduPilot or another autopilot).
bool is_px4(const mavlink::Heartbeat& hb);
/// "GUIDED armed", "AUTO.MISSION disarmed" (PX4), "base_mode 81 armed" without a custom mode.
std::string heartbeat_detail(const mavlink::Heartbeat& hb);

/// The pose of LOCAL_POSITION_NED with the heading of the last ATTITUDE; nullopt without one (a
/// pose without theta would be wrong).
std::optional<ExternalPose> pose_from_local(const mavlink::LocalPositionNed& lp,
                                            const std::optional<mavlink::Attitude>& attitude);
/// The pose of an ODOMETRY frame (velocity in the body FRD frame or in world NED).
ExternalPose pose_from_odometry(const mavlink::Odometry& od);
/// A vehicle's state as its own autopilot would send it, for the relay: NED position, world NED
/// velocity, NED yaw and clockwise yaw rate, stamped `time_boot_ms`.
std::pair<mavlink::LocalPositionNed, mavlink::Attitude> relay_state(const ExternalPose& state,
                                                                    std::uint32_t time_boot_ms);

/// A DO_SET_MODE to a custom mode: ArduPilot Rover mode, or PX4 main mode + sub mode.
mavlink::CommandLong set_mode_command(std::uint32_t mode, std::uint32_t sub);

/// The parser counters that grew from `a` to `b`, named: "crc errors 2, garbage bytes 7".
std::string describe_parse_errors(const mavlink::ParseStats& a, const mavlink::ParseStats& b);

/// A scenario's gps_origin in MAVLink units (degE7, mm).
mavlink::GeoOrigin geo_origin_of(const GpsOrigin& g);
/// Within 1e-7 deg (the SET rounded once) and 1 mm.
bool near_origin(const mavlink::GeoOrigin& a, const mavlink::GeoOrigin& b);

}  // namespace agv
