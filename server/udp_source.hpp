#pragma once
// The two UDP vehicle sources of the ground station. Each owns one socket, one I/O thread and
// its own io_context (nothing on the HTTP side can stall it, and it cannot stall the
// simulator): datagrams in → parse → Fleet (poses, endpoints, counters); Fleet commands out →
// datagrams to the learned endpoints. Asio stays inside the .cpp files.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/fleet.hpp"

namespace agv {

struct UdpSourceOptions {
  std::string bind;                  ///< HOST:PORT to bind (port 0 = any free port)
  double rate_limit_hz = 1000.0;     ///< sustained datagrams/s admitted per remote endpoint
  double rate_burst = 200.0;         ///< datagrams admitted at once per remote endpoint
};

struct MavlinkSourceOptions : UdpSourceOptions {
  MavlinkSourceOptions() { bind = "127.0.0.1:14550"; }  ///< the ground-station convention
  int gcs_system_id = 255;           ///< our HEARTBEAT's system id (GCS convention)
  int gcs_component_id = 190;        ///< MAV_COMP_ID_MISSIONPLANNER
  double heartbeat_hz = 1.0;         ///< issue 5
  bool accept_v1 = true;
  double command_timeout_s = 1.0;    ///< COMMAND_LONG retry interval while no COMMAND_ACK
  int command_retries = 3;           ///< retransmissions after the first COMMAND_LONG
  double setpoint_stream_hz = 10.0;  ///< PX4: setpoints streamed while engaging/engaged (> 2 Hz)
  double offboard_prestream_s = 1.2; ///< PX4: stream this long before DO_SET_MODE(OFFBOARD) (> 1 s)
  double px4_heading_lookahead_s = 0.5;  ///< PX4: velocity points at theta + omega * this
  double mission_timeout_s = 1.0;    ///< relay leader upload: resend MISSION_COUNT / the last item after this
  int mission_retries = 2;           ///< resends after the first (3 tries in all), then the upload fails
  /// After an accepted upload to a vehicle the station engaged (armed): DO_SET_MODE AUTO
  /// (ArduPilot Rover mode 10) or AUTO.MISSION (PX4), with COMMAND_ACK and command_retries.
  bool mission_auto = true;
  /// MAVLink 2 signing: empty = off (signed frames are skipped, counted as malformed); 32 bytes
  /// (e.g. SHA-256 of a passphrase, mavlink::signing_key_from_passphrase) = incoming signed frames
  /// are verified, unsigned ones rejected unless accept_unsigned, and every frame we send is signed.
  std::vector<std::uint8_t> signing_key;
  bool accept_unsigned = false;
};

struct JsonSourceOptions : UdpSourceOptions {
  JsonSourceOptions() { bind = "127.0.0.1:14560"; }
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

/// JSON-over-UDP vehicles and motion-capture bridges; see docs/udp-protocol.md.
/// What a JsonSource saw and sent (for diagnostics and tests; the Fleet counts per endpoint).
struct JsonSourceStats {
  std::uint64_t datagrams = 0;      ///< received, before the rate limit
  std::uint64_t malformed = 0;      ///< parse errors and packets the station does not take
  std::uint64_t rate_limited = 0;
  std::uint64_t duplicates = 0;     ///< dropped by the sequence tracker
  std::uint64_t reordered = 0;      ///< dropped by the sequence tracker (older than the newest)
  std::uint64_t lost = 0;           ///< gaps in senders' seq (net of late arrivals)
  std::uint64_t restarts = 0;       ///< senders that came back with a new session
  std::uint64_t poses = 0;          ///< bodies delivered to Fleet::update_pose
  std::uint64_t unregistered = 0;   ///< bodies / heartbeats of no registered vehicle
  std::uint64_t sent = 0;           ///< datagrams sent (cmd_vel, state, mission)
  std::uint64_t no_endpoint = 0;    ///< commands dropped: the vehicle's endpoint is not known yet
  std::uint64_t send_errors = 0;    ///< encode or send_to failures
};

class JsonSource {
 public:
  static std::unique_ptr<JsonSource> start(const JsonSourceOptions& options, Fleet& fleet, std::string* error);
  ~JsonSource();
  void stop();
  unsigned short port() const;
  JsonSourceStats stats() const;
  struct Impl;

 private:
  explicit JsonSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
