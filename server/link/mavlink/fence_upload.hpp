#pragma once
// The station's keep-out zones as a MAVLink autopilot's fence (docs/mavlink.md "Fence"): the items
// (common.xml MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION and MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION in
// MAV_FRAME_GLOBAL, placed from the vehicle's EKF origin like the relay missions) and their upload
// (the mission protocol with mission_type FENCE, MissionUpload), which first asks the vehicle for
// its EKF origin when it is not known. Pure logic: the caller passes the time and the function
// that puts a frame on the wire.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "control/zones.hpp"
#include "server/link/fleet.hpp"
#include "server/link/mavlink/command_sender.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mission_upload.hpp"

namespace agv {

namespace mavlink {

/// The fence items of the keep-out zones among `zones` (slow zones are left out: a fence has no
/// speed limit), seq 0, 1, …, mission_type FENCE, frame GLOBAL, z = 0, autocontinue 0: a polygon
/// is one VERTEX_EXCLUSION item per vertex, in order, each with param1 = its vertex count; a
/// circle one CIRCLE_EXCLUSION item at its centre with param1 = its radius in metres. Empty, with
/// `error` set, when there is no keep-out zone or a point cannot be placed from `origin`.
std::vector<MissionItemInt> fence_items(const std::vector<Zone>& zones, const GeoOrigin& origin,
                                        std::uint8_t target_system, std::uint8_t target_component,
                                        std::string* error);

/// A fence item's point (vertex or centre) in ENU from `origin`; nullopt for another command.
std::optional<Vec3> fence_item_enu(const MissionItemInt& item, const GeoOrigin& origin);

}  // namespace mavlink

class FenceUpload {
 public:
  using Send = MissionUpload::Send;

  /// `upload`'s mission_type is set to FENCE; `origin_request` paces the origin requests.
  FenceUpload(MissionUploadOptions upload, CommandSenderOptions origin_request);

  /// Replaces any fence upload in flight with the keep-out zones of `zones`. With the vehicle's
  /// `origin` known the items go up at once; without, MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN)
  /// (after SET_GPS_GLOBAL_ORIGIN when `configured`) is resent like a command until on_origin.
  void start(const std::vector<Zone>& zones, const std::optional<mavlink::GeoOrigin>& origin,
             const std::optional<mavlink::GeoOrigin>& configured, MavlinkTarget to, double now,
             const Send& send);
  /// The vehicle's GPS_GLOBAL_ORIGIN: a fence waiting for it goes up.
  void on_origin(const mavlink::GeoOrigin& origin, MavlinkTarget to, double now, const Send& send);
  /// Requests and ACKs of another mission_type are ignored (MissionUpload).
  void on_request(std::uint16_t seq, std::uint8_t target_system, std::uint8_t mission_type,
                  MavlinkTarget to, double now, const Send& send);
  void on_ack(const mavlink::MissionAck& ack);
  /// Resends and timeouts of the origin request and of the upload.
  void poll(double now, MavlinkTarget to, const Send& send);

  const FenceStatus& status() const { return status_; }
  /// True once after each change of status (the caller reports it).
  bool take_changed() { return std::exchange(changed_, false); }

 private:
  void upload(const mavlink::GeoOrigin& origin, MavlinkTarget to, double now, const Send& send);
  void set(FenceState state, std::string detail);

  MissionUpload upload_;
  CommandSender origin_request_;
  std::vector<Zone> zones_;
  std::optional<mavlink::GeoOrigin> configured_;
  FenceStatus status_;
  bool changed_ = false;
};

}  // namespace agv
