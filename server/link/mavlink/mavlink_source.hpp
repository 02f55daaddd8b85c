#pragma once
// MAVLink v2 (v1 accepted) vehicles keyed by system id, on one UDP socket; see docs/mavlink.md.
// One socket, one I/O thread and its own io_context; Asio stays inside the .cpp file.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/link/fleet.hpp"
#include "server/link/udp_source.hpp"

namespace agv {

struct MavlinkSourceOptions : UdpSourceOptions {
  MavlinkSourceOptions() { bind = "127.0.0.1:14550"; }  ///< the ground-station convention
  int gcs_system_id = 255;     ///< our HEARTBEAT's system id (GCS convention)
  int gcs_component_id = 190;  ///< MAV_COMP_ID_MISSIONPLANNER
  double heartbeat_hz = 1.0;   ///< our HEARTBEAT to every registered vehicle's endpoint
  bool accept_v1 = true;
  double command_timeout_s = 1.0;    ///< COMMAND_LONG retry interval while no COMMAND_ACK
  int command_retries = 3;           ///< retransmissions after the first COMMAND_LONG
  double setpoint_stream_hz = 10.0;  ///< PX4: setpoints streamed while engaging/engaged (> 2 Hz)
  double offboard_prestream_s =
      1.2;  ///< PX4: stream this long before DO_SET_MODE(OFFBOARD) (> 1 s)
  double px4_heading_lookahead_s = 0.5;  ///< PX4: velocity points at theta + omega * this
  double mission_timeout_s =
      1.0;  ///< relay leader upload: resend MISSION_COUNT / the last item after this
  int mission_retries = 2;  ///< resends after the first (3 tries in all), then the upload fails
  /// After an accepted upload to a vehicle the station engaged (armed): DO_SET_MODE AUTO
  /// (ArduPilot Rover mode 10) or AUTO.MISSION (PX4), with COMMAND_ACK and command_retries.
  bool mission_auto = true;
  /// MAVLink 2 signing: empty = off (signed frames are skipped, counted as malformed); 32 bytes
  /// (e.g. SHA-256 of a passphrase, mavlink::signing_key_from_passphrase) = incoming signed frames
  /// are verified, unsigned ones rejected unless accept_unsigned, and every frame we send is
  /// signed.
  std::vector<std::uint8_t> signing_key;
  bool accept_unsigned = false;
};

/// MAVLink v2 (v1 accepted) vehicles keyed by system id; see docs/mavlink.md.
class MavlinkSource {
 public:
  /// Binds and starts the I/O thread; registers itself as the Fleet's mavlink commander.
  /// Null + *error (e.g. "cannot bind 127.0.0.1:14550: Address already in use").
  static std::unique_ptr<MavlinkSource> start(const MavlinkSourceOptions& options, Fleet& fleet,
                                              std::string* error);
  ~MavlinkSource();  ///< stop()
  void stop();       ///< unregisters from the Fleet, closes the socket, joins. Idempotent.
  unsigned short port() const;
  struct Impl;

 private:
  explicit MavlinkSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
