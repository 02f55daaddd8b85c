#pragma once
// The JSON-over-UDP vehicle protocol (docs/udp-protocol.md, docs/udp-protocol.schema.json):
// packet types, a parser that never throws and says what is wrong, an encoder that keeps every
// datagram within kMaxDatagram, and the per-sender sequence tracker. No sockets here.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "control/geometry.hpp"

namespace agv::json_udp {

inline constexpr const char* kProto = "agv-udp";
inline constexpr int kVersionMajor = 1;  ///< a packet of another major version is rejected
inline constexpr int kVersionMinor = 0;  ///< any minor version of kVersionMajor is accepted
inline constexpr std::size_t kMaxDatagram = 1200;  ///< bytes; fits any IPv6 path MTU unfragmented
inline constexpr std::size_t kMaxName = 64;        ///< bytes of a body / vehicle name (UTF-8)
inline constexpr std::uint64_t kMaxInteger = (std::uint64_t{1} << 53) - 1;  ///< exact in a double
inline constexpr double kMaxPosition_m = 1.0e6;
inline constexpr double kMaxSpeed_mps = 100.0;
inline constexpr double kMaxYawRate_radps = 100.0;
inline constexpr double kMaxTtl_s = 10.0;

/// Sender time of a packet (unix time when the sender has it; any monotonic clock otherwise).
struct Stamp {
  std::int64_t sec = 0;
  std::uint32_t nsec = 0;  ///< 0..999'999'999
  friend bool operator==(const Stamp&, const Stamp&) = default;
};

struct Vec3 {
  double x = 0.0, y = 0.0, z = 0.0;
  friend bool operator==(const Vec3&, const Vec3&) = default;
};

/// Unit quaternion, ENU world frame ← FLU body frame.
struct Quat {
  double x = 0.0, y = 0.0, z = 0.0, w = 1.0;
  friend bool operator==(const Quat&, const Quat&) = default;
};

/// Yaw (rad, CCW from east, in (-pi, pi]) of a body whose orientation is q (z up).
double yaw_of(const Quat& q);
/// The rotation by `yaw_rad` about z.
Quat quat_of_yaw(double yaw_rad);

/// One body's state: ENU position (m), orientation, optional body-frame velocity.
struct BodyState {
  std::string name;
  Vec3 position{};
  Quat orientation{};
  std::optional<Twist> velocity;  ///< v forward m/s, omega CCW rad/s
  Pose2 pose2() const { return {position.x, position.y, yaw_of(orientation)}; }
  static BodyState from_pose(std::string name, const Pose2& pose,
                             std::optional<Twist> velocity = {});
  friend bool operator==(const BodyState&, const BodyState&) = default;
};

/// Who measured a pose: the vehicle itself (its endpoint is then where its commands go) or a
/// motion-capture bridge (commands go to the endpoint of the vehicle's heartbeats).
enum class Origin { self, mocap };

struct PosePacket {
  Origin origin = Origin::self;
  std::vector<BodyState> bodies;  ///< at least one
  friend bool operator==(const PosePacket&, const PosePacket&) = default;
};
struct HeartbeatPacket {
  std::string vehicle;  ///< the sender's body name
  std::string status;   ///< free text, optional ("" = none)
  friend bool operator==(const HeartbeatPacket&, const HeartbeatPacket&) = default;
};
/// Station → vehicle: drive at (v, omega) until a newer command or ttl_s after reception.
struct CmdVelPacket {
  std::string vehicle;
  double v_mps = 0.0;
  double omega_radps = 0.0;
  double ttl_s = 0.5;
  friend bool operator==(const CmdVelPacket&, const CmdVelPacket&) = default;
};
/// Station → vehicle (relay mode): another vehicle's state, along one topology edge.
struct StatePacket {
  std::string vehicle;  ///< recipient
  BodyState body;       ///< body.name is the vehicle the state is of
  friend bool operator==(const StatePacket&, const StatePacket&) = default;
};
enum class Role { leader, follower };
/// Station → vehicle (relay mode): what this vehicle does in the formation.
struct MissionPacket {
  std::string vehicle;
  Role role = Role::leader;
  std::string leader;                   ///< the leader's body name
  std::vector<Vec2> waypoints;          ///< leader: the path, ENU m
  double speed_mps = 0.0;               ///< leader: cruise speed; 0 for followers
  std::optional<Vec2> slot;             ///< follower: offset in the leader's body frame (FLU), m
  std::vector<std::string> neighbours;  ///< bodies whose states this vehicle receives
  friend bool operator==(const MissionPacket&, const MissionPacket&) = default;
};

using Payload = std::variant<PosePacket, HeartbeatPacket, CmdVelPacket, StatePacket, MissionPacket>;
const char* type_name(const Payload& p);  ///< "pose", "heartbeat", ...

struct Envelope {
  int ver_major = kVersionMajor;
  int ver_minor = kVersionMinor;
  std::uint64_t session = 1;  ///< 1..kMaxInteger, new for every start of the sender
  std::uint64_t seq = 0;      ///< 0..kMaxInteger, +1 per datagram within a session
  Stamp stamp{};
  friend bool operator==(const Envelope&, const Envelope&) = default;
};

struct Packet {
  Envelope envelope;
  Payload payload;
};

/// Either a packet or why the datagram was rejected (one line, names the field).
struct ParseResult {
  std::optional<Packet> packet;
  std::string error;
  bool ok() const { return packet.has_value(); }
};

/// Parses one datagram. Never throws; rejects > kMaxDatagram bytes, invalid JSON or UTF-8,
/// another protocol or major version, wrong types, non-finite or out-of-range numbers. Unknown
/// fields are ignored.
ParseResult parse(std::string_view datagram) noexcept;

/// Encodes a packet (numbers rounded: positions and speeds to 1e-6, quaternions to 1e-9). Empty +
/// *error when it would not fit in kMaxDatagram bytes or a field is out of range. Never throws.
std::string encode(const Envelope& envelope, const Payload& payload, std::string* error = nullptr);

/// Wall-clock stamp now.
Stamp stamp_now();
/// A random session id in 1..kMaxInteger.
std::uint64_t new_session_id();
/// "host:port" / "[v6]:port" → host and port (1..65535, or 0 when allow_zero). False when
/// malformed.
bool split_host_port(std::string_view text, std::string* host, unsigned short* port,
                     bool allow_zero = true);

/// Verdict on one datagram of a sender.
enum class SeqVerdict {
  first,      ///< the first datagram heard from this sender
  ok,         ///< the next one
  lost,       ///< newer, after a gap of `lost` datagrams (accept it)
  duplicate,  ///< seen already (drop it)
  reordered,  ///< older than the newest, not seen before, or from the previous session (drop it)
  restarted,  ///< a new session: the sender restarted (accept it; the tracker resets)
};
const char* to_string(SeqVerdict v);

struct SeqResult {
  SeqVerdict verdict = SeqVerdict::ok;
  std::uint64_t lost = 0;  ///< for SeqVerdict::lost: datagrams missing before this one
  /// Whether the receiver should use the datagram (newer than anything seen in its session).
  bool accept() const {
    return verdict == SeqVerdict::first || verdict == SeqVerdict::ok ||
           verdict == SeqVerdict::lost || verdict == SeqVerdict::restarted;
  }
};

struct SeqCounters {
  std::uint64_t accepted = 0;
  std::uint64_t lost = 0;  ///< gaps seen, minus late arrivals that filled them
  std::uint64_t duplicates = 0;
  std::uint64_t reordered = 0;
  std::uint64_t restarts = 0;
};

/// Sequence state of one sender (one remote endpoint): its session and the last kWindow seqs, so
/// that a late datagram is told apart from a duplicate (as in IPsec anti-replay windows).
class SequenceTracker {
 public:
  static constexpr std::uint64_t kWindow = 64;
  SeqResult observe(std::uint64_t session, std::uint64_t seq);
  const SeqCounters& counters() const { return counters_; }
  std::uint64_t session() const { return session_; }

 private:
  bool started_ = false;
  std::uint64_t session_ = 0, previous_session_ = 0;
  std::uint64_t newest_ = 0;
  std::uint64_t window_ = 0;  ///< bit k set: newest_ - k was received
  SeqCounters counters_;
};

}  // namespace agv::json_udp
