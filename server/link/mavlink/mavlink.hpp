#pragma once
// MAVLink v2 (and v1) codec for the UDP edge: frame encoding, a streaming datagram parser with
// per-source counters, typed rover messages and the ENU <-> NED conversions. Pure code: no
// sockets, no Boost. Layouts and CRC_EXTRA are those of MAVLink's common.xml, checked against
// node-mavlink 2.3.0 (tests/interop/); behaviour: docs/mavlink.md.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace agv::mavlink {

inline constexpr std::uint8_t kMagicV2 = 0xFD;
inline constexpr std::uint8_t kMagicV1 = 0xFE;
inline constexpr std::uint8_t kIflagSigned = 0x01;  // the only defined incompat flag
inline constexpr std::size_t kHeaderLenV2 = 10;     // magic + 9 core header bytes
inline constexpr std::size_t kHeaderLenV1 = 6;
inline constexpr std::size_t kChecksumLen = 2;
inline constexpr std::size_t kSignatureLen = 13;
inline constexpr std::size_t kMaxPayloadLen = 255;
inline constexpr std::size_t kMaxFrameLen =
    kHeaderLenV2 + kMaxPayloadLen + kChecksumLen + kSignatureLen;  // 280

// ---- CRC-16/MCRF4XX (poly 0x1021 reflected, init 0xFFFF, no final xor; check 0x6F91) --------
inline constexpr std::uint16_t kCrcInit = 0xFFFF;
[[nodiscard]] constexpr std::uint16_t crc_accumulate(std::uint8_t byte, std::uint16_t crc) {
  // crc_accumulate() of checksum.h: the byte-wise form of the reflected CCITT polynomial.
  auto tmp = static_cast<std::uint8_t>(byte ^ static_cast<std::uint8_t>(crc & 0xFF));
  tmp = static_cast<std::uint8_t>(tmp ^ static_cast<std::uint8_t>(tmp << 4));
  return static_cast<std::uint16_t>((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4));
}
[[nodiscard]] std::uint16_t crc16_mcrf4xx(std::span<const std::uint8_t> bytes,
                                          std::uint16_t crc = kCrcInit);

// ---- Message table ---------------------------------------------------------------------------
namespace msgid {
inline constexpr std::uint32_t kHeartbeat = 0;
inline constexpr std::uint32_t kSysStatus = 1;
inline constexpr std::uint32_t kAttitude = 30;
inline constexpr std::uint32_t kLocalPositionNed = 32;
inline constexpr std::uint32_t kGlobalPositionInt = 33;
inline constexpr std::uint32_t kMissionRequest = 40;  // deprecated, still sent by older vehicles
inline constexpr std::uint32_t kMissionCurrent = 42;
inline constexpr std::uint32_t kMissionCount = 44;
inline constexpr std::uint32_t kMissionItemReached = 46;
inline constexpr std::uint32_t kMissionAck = 47;
inline constexpr std::uint32_t kSetGpsGlobalOrigin = 48;
inline constexpr std::uint32_t kGpsGlobalOrigin = 49;
inline constexpr std::uint32_t kMissionRequestInt = 51;
inline constexpr std::uint32_t kManualControl = 69;
inline constexpr std::uint32_t kMissionItemInt = 73;
inline constexpr std::uint32_t kCommandLong = 76;
inline constexpr std::uint32_t kCommandAck = 77;
inline constexpr std::uint32_t kSetPositionTargetLocalNed = 84;
inline constexpr std::uint32_t kPositionTargetLocalNed = 85;
inline constexpr std::uint32_t kOdometry = 331;
}  // namespace msgid

struct MessageInfo {
  std::uint32_t id;
  std::uint8_t crc_extra;
  std::uint8_t min_len;  // base fields (MIN_LEN); v1 always sends exactly this
  std::uint8_t len;      // base + extension fields (LEN)
  const char* name;
};
/// The messages we can verify (the table in mavlink_messages.cpp); nullptr for any other id (its
/// CRC cannot be checked).
[[nodiscard]] const MessageInfo* find_message_info(std::uint32_t id);

// ---- Typed messages (fields in wire order) -----------------------------------------------------
struct Heartbeat {
  std::uint32_t custom_mode = 0;
  std::uint8_t type = 0;           // MAV_TYPE: 6 GCS, 10 GROUND_ROVER
  std::uint8_t autopilot = 0;      // MAV_AUTOPILOT: 3 ArduPilot, 8 INVALID, 12 PX4
  std::uint8_t base_mode = 0;      // MAV_MODE_FLAG bits
  std::uint8_t system_status = 0;  // MAV_STATE
  std::uint8_t mavlink_version = 3;
  bool operator==(const Heartbeat&) const = default;
};

struct SysStatus {
  std::uint32_t onboard_control_sensors_present = 0;
  std::uint32_t onboard_control_sensors_enabled = 0;
  std::uint32_t onboard_control_sensors_health = 0;
  std::uint16_t load = 0;                  // [d%]
  std::uint16_t voltage_battery = 0xFFFF;  // [mV], UINT16_MAX = n/a
  std::int16_t current_battery = -1;       // [cA], -1 = n/a
  std::uint16_t drop_rate_comm = 0;        // [c%]
  std::uint16_t errors_comm = 0;
  std::array<std::uint16_t, 4> errors_count{};
  std::int8_t battery_remaining = -1;                          // [%], -1 = n/a
  std::uint32_t onboard_control_sensors_present_extended = 0;  // ext
  std::uint32_t onboard_control_sensors_enabled_extended = 0;  // ext
  std::uint32_t onboard_control_sensors_health_extended = 0;   // ext
  bool operator==(const SysStatus&) const = default;
};

struct Attitude {
  std::uint32_t time_boot_ms = 0;
  float roll = 0, pitch = 0, yaw = 0;                 // [rad], NED/FRD
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;  // [rad/s]
  bool operator==(const Attitude&) const = default;
};

struct LocalPositionNed {
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;     // [m] NED
  float vx = 0, vy = 0, vz = 0;  // [m/s] NED
  bool operator==(const LocalPositionNed&) const = default;
};

struct CommandLong {
  std::array<float, 7> param{};  // param1..param7
  std::uint16_t command = 0;     // MAV_CMD
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t confirmation = 0;
  bool operator==(const CommandLong&) const = default;
};

struct CommandAck {
  std::uint16_t command = 0;
  std::uint8_t result = 0;            // MAV_RESULT
  std::uint8_t progress = 0;          // ext
  std::int32_t result_param2 = 0;     // ext
  std::uint8_t target_system = 0;     // ext
  std::uint8_t target_component = 0;  // ext
  bool operator==(const CommandAck&) const = default;
};

struct SetPositionTargetLocalNed {
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;        // [m]
  float vx = 0, vy = 0, vz = 0;     // [m/s]
  float afx = 0, afy = 0, afz = 0;  // [m/s^2]
  float yaw = 0;                    // [rad]
  float yaw_rate = 0;               // [rad/s], positive clockwise seen from above
  std::uint16_t type_mask = 0;      // POSITION_TARGET_TYPEMASK, bit set = ignore
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t coordinate_frame = 1;  // MAV_FRAME
  bool operator==(const SetPositionTargetLocalNed&) const = default;
};

struct Odometry {
  std::uint64_t time_usec = 0;
  float x = 0, y = 0, z = 0;                          // [m]
  std::array<float, 4> q{1.0F, 0.0F, 0.0F, 0.0F};     // w, x, y, z
  float vx = 0, vy = 0, vz = 0;                       // [m/s]
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;  // [rad/s]
  std::array<float, 21> pose_covariance{};
  std::array<float, 21> velocity_covariance{};
  std::uint8_t frame_id = 0;        // MAV_FRAME
  std::uint8_t child_frame_id = 0;  // MAV_FRAME
  std::uint8_t reset_counter = 0;   // ext
  std::uint8_t estimator_type = 0;  // ext (6 = MOCAP)
  std::int8_t quality = 0;          // ext
  // Not defaulted: NaN covariances (the "unknown" marker) would never compare equal.
};

// ---- Mission protocol (upload GCS -> vehicle; docs/mavlink.md "Missions") ---------------------
// Layouts, CRC_EXTRA, MIN_LEN and LEN checked against mavlink-mappings (node-mavlink 2.3.0,
// common.xml); fields in wire order (largest type first, extensions last, in XML order).
struct MissionRequest {  // 40, deprecated form of MISSION_REQUEST_INT: same layout, answer the same
  std::uint16_t seq = 0;
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t mission_type = 0;  // ext, MAV_MISSION_TYPE (0 = mission)
  bool operator==(const MissionRequest&) const = default;
};

struct MissionCurrent {  // 42
  std::uint16_t seq = 0;
  std::uint16_t total = 0;            // ext, UINT16_MAX = not supported
  std::uint8_t mission_state = 0;     // ext, MISSION_STATE
  std::uint8_t mission_mode = 0;      // ext
  std::uint32_t mission_id = 0;       // ext
  std::uint32_t fence_id = 0;         // ext
  std::uint32_t rally_points_id = 0;  // ext
  bool operator==(const MissionCurrent&) const = default;
};

struct MissionCount {  // 44
  std::uint16_t count = 0;
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t mission_type = 0;  // ext
  std::uint32_t opaque_id = 0;    // ext
  bool operator==(const MissionCount&) const = default;
};

struct MissionItemReached {  // 46
  std::uint16_t seq = 0;
  bool operator==(const MissionItemReached&) const = default;
};

struct MissionAck {  // 47
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t type = 0;          // MAV_MISSION_RESULT (0 = accepted)
  std::uint8_t mission_type = 0;  // ext
  std::uint32_t opaque_id = 0;    // ext
  bool operator==(const MissionAck&) const = default;
};

struct MissionRequestInt {  // 51
  std::uint16_t seq = 0;
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t mission_type = 0;  // ext
  bool operator==(const MissionRequestInt&) const = default;
};

struct MissionItemInt {  // 73
  float param1 = 0, param2 = 0, param3 = 0, param4 = 0;
  std::int32_t x = 0;  // local frames: [m] · 1e4; global frames: latitude [deg] · 1e7
  std::int32_t y = 0;  // local frames: [m] · 1e4; global frames: longitude [deg] · 1e7
  float z = 0;         // [m]
  std::uint16_t seq = 0;
  std::uint16_t command = 0;  // MAV_CMD
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint8_t frame = 0;  // MAV_FRAME
  std::uint8_t current = 0;
  std::uint8_t autocontinue = 0;
  std::uint8_t mission_type = 0;  // ext
  bool operator==(const MissionItemInt&) const = default;
};

// ---- EKF origin (the global position of local NED (0, 0, 0))
// -------------------------------------- Layouts, CRC_EXTRA (SET 41, GPS 39), MIN_LEN and LEN
// checked against mavlink-mappings' common.js (node-mavlink 2.3.0): time_usec is the only extension
// of both.
struct SetGpsGlobalOrigin {    // 48, GCS -> vehicle
  std::int32_t latitude = 0;   // [degE7]
  std::int32_t longitude = 0;  // [degE7]
  std::int32_t altitude = 0;   // [mm] above mean sea level
  std::uint8_t target_system = 0;
  std::uint64_t time_usec = 0;  // ext, 0 = unknown
  bool operator==(const SetGpsGlobalOrigin&) const = default;
};

struct GpsGlobalOrigin {  // 49, vehicle -> GCS (at start, after a SET, on MAV_CMD_REQUEST_MESSAGE)
  std::int32_t latitude = 0;    // [degE7]
  std::int32_t longitude = 0;   // [degE7]
  std::int32_t altitude = 0;    // [mm] above mean sea level
  std::uint64_t time_usec = 0;  // ext, 0 = unknown
  bool operator==(const GpsGlobalOrigin&) const = default;
};

namespace mission_result {  // MAV_MISSION_RESULT
inline constexpr std::uint8_t kAccepted = 0;
inline constexpr std::uint8_t kError = 1;
inline constexpr std::uint8_t kUnsupportedFrame = 2;
inline constexpr std::uint8_t kUnsupported = 3;
inline constexpr std::uint8_t kNoSpace = 4;
inline constexpr std::uint8_t kInvalid = 5;
inline constexpr std::uint8_t kInvalidSequence = 13;
inline constexpr std::uint8_t kDenied = 14;
inline constexpr std::uint8_t kOperationCancelled = 15;
}  // namespace mission_result
/// "MAV_MISSION_NO_SPACE" etc.; "MAV_MISSION_RESULT_<n>" for a value we do not know.
[[nodiscard]] std::string mission_result_name(std::uint8_t result);

/// A verified frame of a known id without a typed struct (GLOBAL_POSITION_INT, MANUAL_CONTROL,
/// POSITION_TARGET_LOCAL_NED): the payload as received (not zero-filled), `len` bytes.
struct RawMessage {
  std::uint32_t msgid = 0;
  std::uint8_t len = 0;
  std::array<std::uint8_t, kMaxPayloadLen> payload{};
};

using Message =
    std::variant<Heartbeat, SysStatus, Attitude, LocalPositionNed, CommandLong, CommandAck,
                 SetPositionTargetLocalNed, Odometry, MissionRequest, MissionCurrent, MissionCount,
                 MissionItemReached, MissionAck, MissionRequestInt, MissionItemInt,
                 SetGpsGlobalOrigin, GpsGlobalOrigin, RawMessage>;

[[nodiscard]] std::uint32_t message_id(const Message& msg);

/// Decodes a payload of a known id (zero-filled up to LEN; bytes beyond LEN ignored).
/// nullopt for an unknown id.
[[nodiscard]] std::optional<Message> decode_payload(std::uint32_t id,
                                                    std::span<const std::uint8_t> payload);

// ---- Encoding ---------------------------------------------------------------------------------
enum class Version : std::uint8_t { v1 = 1, v2 = 2 };

/// Writes one unsigned frame into `out` and returns its length, or 0 if `out` is too small or the
/// message cannot go over v1 (id > 255). v2 payloads are truncated (trailing zeros, first byte
/// kept); v1 payloads are the base fields, untruncated.
std::size_t encode(const Message& msg, std::uint8_t sysid, std::uint8_t compid, std::uint8_t seq,
                   std::span<std::uint8_t> out, Version version = Version::v2);
/// The same into a new vector (empty when the message cannot be encoded).
[[nodiscard]] std::vector<std::uint8_t> encode(const Message& msg, std::uint8_t sysid,
                                               std::uint8_t compid, std::uint8_t seq,
                                               Version version = Version::v2);

/// A MAVLink 2 signing secret key (32 bytes).
using SigningKey = std::array<std::uint8_t, 32>;
/// SHA-256 (FIPS 180-4) of `bytes`, for MAVLink 2 signing.
[[nodiscard]] std::array<std::uint8_t, 32> sha256(std::span<const std::uint8_t> bytes);
/// SHA-256 of a passphrase: the key Mission Planner and node-mavlink derive from it.
[[nodiscard]] SigningKey signing_key_from_passphrase(std::string_view passphrase);
/// Signs an encoded v2 frame in place: sets the signed incompat flag, recomputes the CRC and
/// appends link_id, the 48-bit timestamp (10 µs units since 2015-01-01) and the 6-byte
/// signature = first 48 bits of SHA-256(key ‖ frame ‖ link_id ‖ timestamp). False for
/// a v1 or malformed frame.
bool sign_frame(std::vector<std::uint8_t>& frame, const SigningKey& key, std::uint8_t link_id,
                std::uint64_t timestamp);

// ---- Parsing ----------------------------------------------------------------------------------
struct FrameHeader {
  Version version = Version::v2;
  std::uint8_t len = 0;  // payload length on the wire
  std::uint8_t incompat_flags = 0;
  std::uint8_t compat_flags = 0;
  std::uint8_t seq = 0;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint32_t msgid = 0;
};

struct Frame {
  FrameHeader header;
  Message message;
};

/// Counters per source (one Parser per UDP endpoint). Every byte of a datagram ends up either in
/// an accepted frame, a skipped frame (signed, unknown id) or garbage_bytes.
struct ParseStats {
  std::uint64_t datagrams = 0;
  std::uint64_t frames_ok = 0;           // CRC verified and decoded
  std::uint64_t v1_frames = 0;           // of frames_ok, how many were MAVLink 1
  std::uint64_t crc_errors = 0;          // known id, checksum mismatch
  std::uint64_t unknown_ids = 0;         // no CRC_EXTRA: skipped unverified
  std::uint64_t signed_skipped = 0;      // signed frames (signing not implemented): skipped
  std::uint64_t bad_incompat_flags = 0;  // unknown incompat bits: dropped
  std::uint64_t incomplete = 0;          // header or payload runs past the end of the datagram
  std::uint64_t truncated = 0;           // of frames_ok, payload shorter than LEN (zero-filled)
  std::uint64_t extended = 0;            // of frames_ok, payload longer than LEN (extra ignored)
  std::uint64_t garbage_bytes = 0;       // bytes skipped while looking for a start of frame
  std::uint64_t lost = 0;                // sequence gaps summed over all (sysid, compid)
  std::uint64_t v1_rejected = 0;         // valid v1 frames dropped because accept_v1 is false
  std::uint64_t signed_ok = 0;           // of frames_ok, signature verified with the key
  std::uint64_t bad_signatures = 0;      // signed, valid CRC, signature mismatch: dropped
  std::uint64_t replayed = 0;  // signed, timestamp not newer than its stream's last: dropped
  std::uint64_t unsigned_rejected =
      0;  // valid unsigned frames dropped: a key is set, accept_unsigned false
};

struct ParserConfig {
  bool accept_v1 = true;
  /// MAVLink 2 signing: without a key signed frames are skipped (signed_skipped); with one
  /// their signature is verified and only verified, non-replayed frames are accepted.
  std::optional<SigningKey> signing_key;
  /// With a key: accept unsigned frames too (default: reject them).
  bool accept_unsigned = false;
};

/// Sequence tracking of one (sysid, compid) link.
struct LinkSeq {
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint8_t last_seq = 0;
  std::uint64_t frames = 0;
  std::uint64_t lost = 0;
};

/// Streaming parser over datagrams. A frame never spans datagrams (UDP), so each datagram is
/// scanned on its own: skip to a magic byte, check the header fits, check the CRC with CRC_EXTRA,
/// and on any failure resynchronise one byte after the failed magic.
class Parser {
 public:
  explicit Parser(ParserConfig config = {}) : config_(config) {}

  /// Scans `datagram` from `pos` and returns the next accepted frame, advancing `pos` past it;
  /// nullopt (and pos == size) when the datagram holds no further valid frame.
  std::optional<Frame> next(std::span<const std::uint8_t> datagram, std::size_t& pos);

  /// Calls `on_frame(const Frame&)` for every accepted frame of the datagram, in order.
  template <class F>
  void parse_datagram(std::span<const std::uint8_t> datagram, F&& on_frame) {
    ++stats_.datagrams;
    std::size_t pos = 0;
    while (auto frame = next(datagram, pos)) on_frame(*frame);
  }
  /// Convenience for tests: all frames of a datagram.
  std::vector<Frame> parse_datagram(std::span<const std::uint8_t> datagram);

  [[nodiscard]] const ParseStats& stats() const { return stats_; }
  [[nodiscard]] const std::vector<LinkSeq>& links() const { return links_; }
  void reset_stats() {
    stats_ = {};
    links_.clear();
  }

 private:
  void track_seq(const FrameHeader& h);
  /// The signing rules for a frame with a valid CRC: a signed one needs a key and a verified
  /// signature; an unsigned one passes without a key, or with accept_unsigned. Counts refusals.
  bool signing_admits(std::span<const std::uint8_t> frame, const FrameHeader& h);
  /// Signature check of the signed frame at d[0, total) plus the replay rule.
  bool verify_signature(std::span<const std::uint8_t> frame, const FrameHeader& h);
  struct SignStream {  // (sysid, compid, link_id) → last accepted timestamp
    std::uint8_t sysid, compid, link_id;
    std::uint64_t timestamp;
  };
  std::vector<SignStream> sign_streams_;

  ParserConfig config_;
  ParseStats stats_;
  std::vector<LinkSeq> links_;  // few components per source: a linear scan beats a map
  std::size_t last_link_ = 0;
};

// ---- ENU (inside) <-> NED (MAVLink) -----------------------------------------------------------
struct Vec3 {
  double x = 0, y = 0, z = 0;
  bool operator==(const Vec3&) const = default;
};
/// x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu; the swap is its own inverse.
[[nodiscard]] constexpr Vec3 enu_to_ned(Vec3 v) { return {v.y, v.x, -v.z}; }
[[nodiscard]] constexpr Vec3 ned_to_enu(Vec3 v) { return {v.y, v.x, -v.z}; }
/// ψ_ned = π/2 − ψ_enu wrapped to (−π, π]; the same formula maps NED back to ENU.
[[nodiscard]] double yaw_enu_to_ned(double yaw_enu);
[[nodiscard]] double yaw_ned_to_enu(double yaw_ned);
/// A NED yaw rate is positive clockwise seen from above: r_ned = −ω_enu.
[[nodiscard]] constexpr double yaw_rate_enu_to_ned(double omega_enu) { return -omega_enu; }
[[nodiscard]] constexpr double yaw_rate_ned_to_enu(double r_ned) { return -r_ned; }
/// Body FLU (forward, left, up) <-> body FRD (forward, right, down).
[[nodiscard]] constexpr Vec3 flu_to_frd(Vec3 v) { return {v.x, -v.y, -v.z}; }
[[nodiscard]] constexpr Vec3 frd_to_flu(Vec3 v) { return {v.x, -v.y, -v.z}; }
/// Yaw (heading) of a NED/FRD quaternion (w, x, y, z), [rad] in NED.
[[nodiscard]] double yaw_from_quaternion(const std::array<float, 4>& q_wxyz);

namespace frame {
inline constexpr std::uint8_t kGlobal = 0;  // lat/lon, altitude above mean sea level
inline constexpr std::uint8_t kLocalNed = 1;
inline constexpr std::uint8_t kMission = 2;  // not a coordinate frame: a command without position
inline constexpr std::uint8_t kGlobalRelativeAlt = 3;  // lat/lon, altitude above home
inline constexpr std::uint8_t kGlobalInt = 5;          // deprecated alias of kGlobal (ints implied)
inline constexpr std::uint8_t kGlobalRelativeAltInt = 6;  // deprecated alias of kGlobalRelativeAlt
inline constexpr std::uint8_t kLocalOffsetNed = 7;
inline constexpr std::uint8_t kBodyNed = 8;
inline constexpr std::uint8_t kBodyOffsetNed = 9;
}  // namespace frame
namespace typemask {
inline constexpr std::uint16_t kVelYawRate = 1511;  // 0x05E7: vx, vy, vz, yaw_rate used (ArduPilot)
inline constexpr std::uint16_t kVelocity = 3559;    // 0x0DE7: vx, vy, vz used
}  // namespace typemask
namespace cmd {  // MAV_CMD values used in missions
inline constexpr std::uint16_t kNavWaypoint = 16;
inline constexpr std::uint16_t kDoChangeSpeed = 178;
// Fence items (mission_type FENCE): x/y = latitude/longitude; common.xml MAV_CMD 5002, 5004
inline constexpr std::uint16_t kNavFencePolygonVertexExclusion = 5002;  // param1 = vertex count
inline constexpr std::uint16_t kNavFenceCircleExclusion = 5004;         // param1 = radius [m]
}  // namespace cmd
namespace mission_type {  // MAV_MISSION_TYPE
inline constexpr std::uint8_t kMission = 0;
inline constexpr std::uint8_t kFence = 1;
}  // namespace mission_type

/// MISSION_ITEM_INT x / y of local frames: [m] · 1e4 (common.xml).
inline constexpr double kLocalItemScale = 1e4;

/// The items of a waypoint route in MAV_FRAME_LOCAL_NED (docs/mavlink.md "Missions"):
/// [home placeholder (ArduPilot: item 0 is home, never executed) at `home_enu`,] DO_CHANGE_SPEED
/// (frame MISSION, p1 = 1 ground speed, p2 = speed, p3 = −1 throttle unchanged), then one
/// NAV_WAYPOINT per point with x = y_enu · 1e4, y = x_enu · 1e4 (ENU → NED), z = 0,
/// autocontinue 1; seq 0, 1, 2, … and the given target. Empty + *error for no waypoints, a
/// non-finite or out-of-range coordinate (|m| · 1e4 must fit int32) or a speed that is not > 0.
[[nodiscard]] std::vector<MissionItemInt> local_waypoint_mission(
    const std::vector<Vec3>& waypoints_enu, double speed_mps, const std::optional<Vec3>& home_enu,
    std::uint8_t target_system, std::uint8_t target_component, std::string* error);
/// ENU position of a NAV_WAYPOINT item in MAV_FRAME_LOCAL_NED; nullopt for any other item.
[[nodiscard]] std::optional<Vec3> local_item_enu(const MissionItemInt& item);

// ---- Local ENU <-> global, ArduPilot's flat-earth model
// ------------------------------------------ libraries/AP_Common/Location.cpp (ArduPilot master):
// get_distance_NE / get_vector_xy_from_origin_NE
//   north = (lat − lat0) · LOCATION_SCALING_FACTOR
//   east  = diff_longitude(lon, lon0) · LOCATION_SCALING_FACTOR · longitude_scale((lat + lat0) / 2)
//   longitude_scale(lat) = max(cos(lat · 1e-7 · π/180), 0.01)
// with lat, lon in 1e-7 deg (int32; (lat + lat0) / 2 an integer division), and Location::offset for
// the other direction. A MISSION_ITEM_INT in a global frame lands, in the vehicle's local frame,
// where get_vector_xy_from_origin_NE maps it, so our ENU → global is that formula solved for (lat,
// lon).
/// [m] per 1e-7 deg of latitude (and of longitude at the equator): 1e-7 · π/180 · 6378100 m.
inline constexpr double kLocationScalingFactor = 0.011131884502145034;
/// Beyond this offset from the origin a flat-earth conversion is refused (our bound: ArduPilot's
/// own formulas drift by metres per 100 km; a formation field is a few hundred metres).
inline constexpr double kMaxGlobalOffsetM = 100000.0;

/// A vehicle's EKF origin: where its local NED (0, 0, 0) is.
struct GeoOrigin {
  std::int32_t lat_e7 = 0;  // [degE7]
  std::int32_t lon_e7 = 0;  // [degE7]
  std::int32_t alt_mm = 0;  // [mm] above mean sea level
  bool operator==(const GeoOrigin&) const = default;
};
/// |lat| <= 90°, |lon| <= 180°.
[[nodiscard]] bool valid_origin(const GeoOrigin& o);
/// "lat 47.3977419 lon 8.5455938 alt 488.000 m".
[[nodiscard]] std::string origin_text(const GeoOrigin& o);
/// ArduPilot's longitude_scale of a latitude in 1e-7 deg: cos(lat), clamped at 0.01.
[[nodiscard]] double longitude_scale(double lat_e7);
/// ArduPilot's diff_longitude: lon1 − lon2 [1e-7 deg] wrapped into [−180°, 180°].
[[nodiscard]] std::int64_t diff_longitude_e7(std::int64_t lon1_e7, std::int64_t lon2_e7);

/// A global point in 1e-7 deg, not yet rounded (the continuous form of the conversion).
struct GlobalPointE7 {
  double lat_e7 = 0;
  double lon_e7 = 0;
};
/// Continuous forms (no quantisation), exact inverses of each other up to double rounding.
[[nodiscard]] GlobalPointE7 enu_to_global(const GeoOrigin& o, double east_m, double north_m);
[[nodiscard]] Vec3 global_to_enu(const GeoOrigin& o, GlobalPointE7 g);  // z = 0

/// The wire form: lat rounded to the nearest 1e-7 deg first, then lon with the longitude scale of
/// the integer mid-latitude (lat + lat0) / 2 ArduPilot will use, rounded, wrapped to ±180°. Error
/// of the round trip: ≤ half a unit per axis, ≤ 5.6 mm. nullopt for a non-finite offset, one
/// beyond kMaxGlobalOffsetM or a latitude beyond ±90°.
struct GlobalIntE7 {
  std::int32_t lat_e7 = 0;
  std::int32_t lon_e7 = 0;
  bool operator==(const GlobalIntE7&) const = default;
};
[[nodiscard]] std::optional<GlobalIntE7> enu_to_global_e7(const GeoOrigin& o, double east_m,
                                                          double north_m);
/// ArduPilot's get_vector_xy_from_origin_NE (integer mid-latitude) as ENU, z = 0.
[[nodiscard]] Vec3 global_e7_to_enu(const GeoOrigin& o, std::int32_t lat_e7, std::int32_t lon_e7);

/// The same route as local_waypoint_mission, with every position a MISSION_ITEM_INT in
/// MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (6): x = lat, y = lon in 1e-7 deg relative to the vehicle's
/// EKF origin `origin` (enu_to_global_e7), z = 0 m above home. What ArduPilot Rover and PX4 take
/// (they refuse local frames with MAV_MISSION_UNSUPPORTED_FRAME). Empty + *error as
/// local_waypoint_mission, or for an invalid origin / a position the conversion refuses.
[[nodiscard]] std::vector<MissionItemInt> global_waypoint_mission(
    const std::vector<Vec3>& waypoints_enu, double speed_mps, const std::optional<Vec3>& home_enu,
    const GeoOrigin& origin, std::uint8_t target_system, std::uint8_t target_component,
    std::string* error);
/// ENU position (relative to `origin`) of a NAV_WAYPOINT item in a global frame (0, 3, 5, 6);
/// nullopt for any other item.
[[nodiscard]] std::optional<Vec3> global_item_enu(const MissionItemInt& item,
                                                  const GeoOrigin& origin);
[[nodiscard]] constexpr bool is_global_frame(std::uint8_t f) {
  return f == frame::kGlobal || f == frame::kGlobalRelativeAlt || f == frame::kGlobalInt ||
         f == frame::kGlobalRelativeAltInt;
}

/// The differential-drive command (v forward [m/s], ω [rad/s] counter-clockwise, ENU/FLU) as an
/// ArduPilot Guided setpoint: frame BODY_NED (8) or BODY_OFFSET_NED (9), type_mask 1511,
/// vx = v, vy = 0, vz = 0, yaw_rate = −ω (ENU counter-clockwise is NED clockwise).
[[nodiscard]] SetPositionTargetLocalNed body_velocity_setpoint(
    double v_mps, double omega_enu_rps, std::uint8_t target_system, std::uint8_t target_component,
    std::uint32_t time_boot_ms = 0, std::uint8_t coordinate_frame = frame::kBodyNed);
/// A world-frame velocity (ENU, [m/s]) as a LOCAL_NED velocity-only setpoint (type_mask 3559),
/// the PX4 rover path.
[[nodiscard]] SetPositionTargetLocalNed local_velocity_setpoint(double vx_enu_mps,
                                                                double vy_enu_mps,
                                                                std::uint8_t target_system,
                                                                std::uint8_t target_component,
                                                                std::uint32_t time_boot_ms = 0);

}  // namespace agv::mavlink
