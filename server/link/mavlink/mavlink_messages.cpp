// The MAVLink messages we know: the message table (id, CRC_EXTRA, lengths), each typed message's
// wire layout (one field list serving encoder and decoder), payload encoding and decoding, the
// MAV_MISSION_RESULT names, and the ENU <-> NED conversions and velocity setpoints.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numbers>
#include <type_traits>

#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mavlink_detail.hpp"

namespace agv::mavlink {

namespace {

// The messages we know (id, CRC_EXTRA, MIN_LEN, LEN), sorted by id for the lookup below.
constexpr std::array<MessageInfo, 20> kMessages{{
    {msgid::kHeartbeat, 50, 9, 9, "HEARTBEAT"},
    {msgid::kSysStatus, 124, 31, 43, "SYS_STATUS"},
    {msgid::kAttitude, 39, 28, 28, "ATTITUDE"},
    {msgid::kLocalPositionNed, 185, 28, 28, "LOCAL_POSITION_NED"},
    {msgid::kGlobalPositionInt, 104, 28, 28, "GLOBAL_POSITION_INT"},
    // Mission protocol: CRC_EXTRA (MAGIC_NUMBER), MIN_LEN, LEN as in mavlink-mappings'
    // common.js (node-mavlink 2.3.0): LEN = its PAYLOAD_LENGTH, MIN_LEN = up to the first
    // extension field.
    {msgid::kMissionRequest, 230, 4, 5, "MISSION_REQUEST"},
    {msgid::kMissionCurrent, 28, 2, 18, "MISSION_CURRENT"},
    {msgid::kMissionCount, 221, 4, 9, "MISSION_COUNT"},
    {msgid::kMissionItemReached, 11, 2, 2, "MISSION_ITEM_REACHED"},
    {msgid::kMissionAck, 153, 3, 8, "MISSION_ACK"},
    {msgid::kSetGpsGlobalOrigin, 41, 13, 21, "SET_GPS_GLOBAL_ORIGIN"},
    {msgid::kGpsGlobalOrigin, 39, 12, 20, "GPS_GLOBAL_ORIGIN"},
    {msgid::kMissionRequestInt, 196, 4, 5, "MISSION_REQUEST_INT"},
    {msgid::kManualControl, 243, 11, 30, "MANUAL_CONTROL"},
    {msgid::kMissionItemInt, 38, 37, 38, "MISSION_ITEM_INT"},
    {msgid::kCommandLong, 152, 33, 33, "COMMAND_LONG"},
    {msgid::kCommandAck, 143, 3, 10, "COMMAND_ACK"},
    {msgid::kSetPositionTargetLocalNed, 143, 53, 53, "SET_POSITION_TARGET_LOCAL_NED"},
    {msgid::kPositionTargetLocalNed, 140, 51, 51, "POSITION_TARGET_LOCAL_NED"},
    {msgid::kOdometry, 91, 230, 233, "ODOMETRY"},
}};

// Little-endian field access at a running offset. One field list per message (in wire order)
// serves both directions, so encoder and decoder cannot disagree on an offset.
class Writer {
 public:
  explicit Writer(std::uint8_t* buf) : buf_(buf) {}
  template <class T>
  void operator()(const T& v) {
    if constexpr (std::is_same_v<T, float>) {
      put(std::bit_cast<std::uint32_t>(v), 4);
    } else if constexpr (std::is_integral_v<T>) {
      put(static_cast<std::uint64_t>(static_cast<std::make_unsigned_t<T>>(v)), sizeof(T));
    } else {
      for (const auto& e : v) (*this)(e);  // std::array
    }
  }
  [[nodiscard]] std::size_t offset() const { return off_; }

 private:
  void put(std::uint64_t v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) buf_[off_++] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::uint8_t* buf_;
  std::size_t off_ = 0;
};

class Reader {
 public:
  explicit Reader(const std::uint8_t* buf) : buf_(buf) {}
  template <class T>
  void operator()(T& v) {
    if constexpr (std::is_same_v<T, float>) {
      v = std::bit_cast<float>(static_cast<std::uint32_t>(get(4)));
    } else if constexpr (std::is_integral_v<T>) {
      v = static_cast<T>(static_cast<std::make_unsigned_t<T>>(get(sizeof(T))));
    } else {
      for (auto& e : v) (*this)(e);
    }
  }
  [[nodiscard]] std::size_t offset() const { return off_; }

 private:
  std::uint64_t get(std::size_t n) {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(buf_[off_++]) << (8 * i);
    return v;
  }
  const std::uint8_t* buf_;
  std::size_t off_ = 0;
};

// Field lists in wire order; M is the message, possibly const. A table, one branch per message

// The leading fields of LOCAL_POSITION_NED and SET_POSITION_TARGET_LOCAL_NED, in wire order.
template <class IO, class M>
void time_position_velocity(IO& io, M& m) {
  io(m.time_boot_ms);
  io(m.x);
  io(m.y);
  io(m.z);
  io(m.vx);
  io(m.vy);
  io(m.vz);
}

// (exempt from the function-size rule: splitting it would scatter the wire layout).
template <class IO, class M>
void fields(IO& io, M& m) {  // NOLINT(readability-function-size)
  using T = std::remove_const_t<M>;
  if constexpr (std::is_same_v<T, Heartbeat>) {
    io(m.custom_mode);
    io(m.type);
    io(m.autopilot);
    io(m.base_mode);
    io(m.system_status);
    io(m.mavlink_version);
  } else if constexpr (std::is_same_v<T, SysStatus>) {
    io(m.onboard_control_sensors_present);
    io(m.onboard_control_sensors_enabled);
    io(m.onboard_control_sensors_health);
    io(m.load);
    io(m.voltage_battery);
    io(m.current_battery);
    io(m.drop_rate_comm);
    io(m.errors_comm);
    io(m.errors_count);
    io(m.battery_remaining);
    io(m.onboard_control_sensors_present_extended);
    io(m.onboard_control_sensors_enabled_extended);
    io(m.onboard_control_sensors_health_extended);
  } else if constexpr (std::is_same_v<T, Attitude>) {
    io(m.time_boot_ms);
    io(m.roll);
    io(m.pitch);
    io(m.yaw);
    io(m.rollspeed);
    io(m.pitchspeed);
    io(m.yawspeed);
  } else if constexpr (std::is_same_v<T, LocalPositionNed>) {
    time_position_velocity(io, m);
  } else if constexpr (std::is_same_v<T, CommandLong>) {
    io(m.param);
    io(m.command);
    io(m.target_system);
    io(m.target_component);
    io(m.confirmation);
  } else if constexpr (std::is_same_v<T, CommandAck>) {
    io(m.command);
    io(m.result);
    io(m.progress);
    io(m.result_param2);
    io(m.target_system);
    io(m.target_component);
  } else if constexpr (std::is_same_v<T, SetPositionTargetLocalNed>) {
    time_position_velocity(io, m);
    io(m.afx);
    io(m.afy);
    io(m.afz);
    io(m.yaw);
    io(m.yaw_rate);
    io(m.type_mask);
    io(m.target_system);
    io(m.target_component);
    io(m.coordinate_frame);
  } else if constexpr (std::is_same_v<T, Odometry>) {
    io(m.time_usec);
    io(m.x);
    io(m.y);
    io(m.z);
    io(m.q);
    io(m.vx);
    io(m.vy);
    io(m.vz);
    io(m.rollspeed);
    io(m.pitchspeed);
    io(m.yawspeed);
    io(m.pose_covariance);
    io(m.velocity_covariance);
    io(m.frame_id);
    io(m.child_frame_id);
    io(m.reset_counter);
    io(m.estimator_type);
    io(m.quality);
  } else if constexpr (std::is_same_v<T, MissionRequest> || std::is_same_v<T, MissionRequestInt>) {
    io(m.seq);
    io(m.target_system);
    io(m.target_component);
    io(m.mission_type);
  } else if constexpr (std::is_same_v<T, MissionCurrent>) {
    io(m.seq);
    io(m.total);
    io(m.mission_state);
    io(m.mission_mode);
    io(m.mission_id);
    io(m.fence_id);
    io(m.rally_points_id);
  } else if constexpr (std::is_same_v<T, MissionCount>) {
    io(m.count);
    io(m.target_system);
    io(m.target_component);
    io(m.mission_type);
    io(m.opaque_id);
  } else if constexpr (std::is_same_v<T, MissionItemReached>) {
    io(m.seq);
  } else if constexpr (std::is_same_v<T, MissionAck>) {
    io(m.target_system);
    io(m.target_component);
    io(m.type);
    io(m.mission_type);
    io(m.opaque_id);
  } else if constexpr (std::is_same_v<T, MissionItemInt>) {
    io(m.param1);
    io(m.param2);
    io(m.param3);
    io(m.param4);
    io(m.x);
    io(m.y);
    io(m.z);
    io(m.seq);
    io(m.command);
    io(m.target_system);
    io(m.target_component);
    io(m.frame);
    io(m.current);
    io(m.autocontinue);
    io(m.mission_type);
  } else if constexpr (std::is_same_v<T, SetGpsGlobalOrigin>) {
    io(m.latitude);
    io(m.longitude);
    io(m.altitude);
    io(m.target_system);
    io(m.time_usec);
  } else if constexpr (std::is_same_v<T, GpsGlobalOrigin>) {
    io(m.latitude);
    io(m.longitude);
    io(m.altitude);
    io(m.time_usec);
  }
}

template <class T>
Message decode_as(const std::uint8_t* zero_filled) {
  T m{};
  Reader r(zero_filled);
  fields(r, m);
  return m;
}

}  // namespace

const MessageInfo* find_message_info(std::uint32_t id) {
  // Twenty entries: a linear scan is as fast as anything cleverer and branch-predicts well.
  for (const auto& info : kMessages) {
    if (info.id == id) return &info;
  }
  return nullptr;
}

std::uint32_t message_id(const Message& msg) {
  return std::visit(
      [](const auto& m) -> std::uint32_t {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, Heartbeat>)
          return msgid::kHeartbeat;
        else if constexpr (std::is_same_v<T, SysStatus>)
          return msgid::kSysStatus;
        else if constexpr (std::is_same_v<T, Attitude>)
          return msgid::kAttitude;
        else if constexpr (std::is_same_v<T, LocalPositionNed>)
          return msgid::kLocalPositionNed;
        else if constexpr (std::is_same_v<T, CommandLong>)
          return msgid::kCommandLong;
        else if constexpr (std::is_same_v<T, CommandAck>)
          return msgid::kCommandAck;
        else if constexpr (std::is_same_v<T, SetPositionTargetLocalNed>)
          return msgid::kSetPositionTargetLocalNed;
        else if constexpr (std::is_same_v<T, Odometry>)
          return msgid::kOdometry;
        else if constexpr (std::is_same_v<T, MissionRequest>)
          return msgid::kMissionRequest;
        else if constexpr (std::is_same_v<T, MissionCurrent>)
          return msgid::kMissionCurrent;
        else if constexpr (std::is_same_v<T, MissionCount>)
          return msgid::kMissionCount;
        else if constexpr (std::is_same_v<T, MissionItemReached>)
          return msgid::kMissionItemReached;
        else if constexpr (std::is_same_v<T, MissionAck>)
          return msgid::kMissionAck;
        else if constexpr (std::is_same_v<T, MissionRequestInt>)
          return msgid::kMissionRequestInt;
        else if constexpr (std::is_same_v<T, MissionItemInt>)
          return msgid::kMissionItemInt;
        else if constexpr (std::is_same_v<T, SetGpsGlobalOrigin>)
          return msgid::kSetGpsGlobalOrigin;
        else if constexpr (std::is_same_v<T, GpsGlobalOrigin>)
          return msgid::kGpsGlobalOrigin;
        else
          return m.msgid;
      },
      msg);
}

std::optional<Message> decode_payload(std::uint32_t id, std::span<const std::uint8_t> payload) {
  const MessageInfo* info = find_message_info(id);
  if (info == nullptr) return std::nullopt;
  // Ids without a typed struct (GLOBAL_POSITION_INT, MANUAL_CONTROL, POSITION_TARGET_LOCAL_NED).
  if (id == msgid::kGlobalPositionInt || id == msgid::kManualControl ||
      id == msgid::kPositionTargetLocalNed) {
    RawMessage raw;
    raw.msgid = id;
    raw.len = static_cast<std::uint8_t>(std::min(payload.size(), kMaxPayloadLen));
    if (raw.len > 0) std::memcpy(raw.payload.data(), payload.data(), raw.len);
    return raw;
  }
  // A receiver zero-fills the payload up to LEN and ignores bytes beyond it.
  std::array<std::uint8_t, kMaxPayloadLen> buf;
  const std::size_t n = std::min<std::size_t>(payload.size(), info->len);
  if (n > 0) std::memcpy(buf.data(), payload.data(), n);
  std::memset(buf.data() + n, 0, info->len - n);
  switch (id) {
    case msgid::kHeartbeat:
      return decode_as<Heartbeat>(buf.data());
    case msgid::kSysStatus:
      return decode_as<SysStatus>(buf.data());
    case msgid::kAttitude:
      return decode_as<Attitude>(buf.data());
    case msgid::kLocalPositionNed:
      return decode_as<LocalPositionNed>(buf.data());
    case msgid::kCommandLong:
      return decode_as<CommandLong>(buf.data());
    case msgid::kCommandAck:
      return decode_as<CommandAck>(buf.data());
    case msgid::kSetPositionTargetLocalNed:
      return decode_as<SetPositionTargetLocalNed>(buf.data());
    case msgid::kMissionRequest:
      return decode_as<MissionRequest>(buf.data());
    case msgid::kMissionCurrent:
      return decode_as<MissionCurrent>(buf.data());
    case msgid::kMissionCount:
      return decode_as<MissionCount>(buf.data());
    case msgid::kMissionItemReached:
      return decode_as<MissionItemReached>(buf.data());
    case msgid::kMissionAck:
      return decode_as<MissionAck>(buf.data());
    case msgid::kMissionRequestInt:
      return decode_as<MissionRequestInt>(buf.data());
    case msgid::kMissionItemInt:
      return decode_as<MissionItemInt>(buf.data());
    case msgid::kSetGpsGlobalOrigin:
      return decode_as<SetGpsGlobalOrigin>(buf.data());
    case msgid::kGpsGlobalOrigin:
      return decode_as<GpsGlobalOrigin>(buf.data());
    case msgid::kOdometry:
      return decode_as<Odometry>(buf.data());
    default:
      return std::nullopt;  // unreachable: every id of the table is handled above
  }
}

std::string mission_result_name(std::uint8_t r) {
  // MAV_MISSION_RESULT (common.xml; values checked against mavlink-mappings' MavMissionResult).
  static constexpr std::array<const char*, 16> kNames{"MAV_MISSION_ACCEPTED",
                                                      "MAV_MISSION_ERROR",
                                                      "MAV_MISSION_UNSUPPORTED_FRAME",
                                                      "MAV_MISSION_UNSUPPORTED",
                                                      "MAV_MISSION_NO_SPACE",
                                                      "MAV_MISSION_INVALID",
                                                      "MAV_MISSION_INVALID_PARAM1",
                                                      "MAV_MISSION_INVALID_PARAM2",
                                                      "MAV_MISSION_INVALID_PARAM3",
                                                      "MAV_MISSION_INVALID_PARAM4",
                                                      "MAV_MISSION_INVALID_PARAM5_X",
                                                      "MAV_MISSION_INVALID_PARAM6_Y",
                                                      "MAV_MISSION_INVALID_PARAM7",
                                                      "MAV_MISSION_INVALID_SEQUENCE",
                                                      "MAV_MISSION_DENIED",
                                                      "MAV_MISSION_OPERATION_CANCELLED"};
  if (r < kNames.size()) return kNames[r];
  return "MAV_MISSION_RESULT_" + std::to_string(r);
}

namespace detail {

std::size_t write_payload(const Message& msg, std::span<std::uint8_t, kMaxPayloadLen> payload) {
  if (const auto* raw = std::get_if<RawMessage>(&msg)) {
    std::memcpy(payload.data(), raw->payload.data(), raw->len);
    return raw->len;
  }
  std::size_t len = 0;
  std::visit(
      [&](const auto& m) {
        if constexpr (!std::is_same_v<std::decay_t<decltype(m)>, RawMessage>) {
          Writer w(payload.data());
          fields(w, m);
          len = w.offset();
        }
      },
      msg);
  return len;
}

}  // namespace detail

namespace {
double wrap_pi(double a) {
  // Wraps to (−π, π].
  constexpr double two_pi = 2.0 * std::numbers::pi;
  a = std::remainder(a, two_pi);
  if (a <= -std::numbers::pi) a += two_pi;
  return a;
}
}  // namespace

double yaw_enu_to_ned(double yaw_enu) { return wrap_pi(std::numbers::pi / 2.0 - yaw_enu); }
double yaw_ned_to_enu(double yaw_ned) { return wrap_pi(std::numbers::pi / 2.0 - yaw_ned); }

double yaw_from_quaternion(const std::array<float, 4>& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

SetPositionTargetLocalNed body_velocity_setpoint(double v_mps, double omega_enu_rps,
                                                 std::uint8_t target_system,
                                                 std::uint8_t target_component,
                                                 std::uint32_t time_boot_ms,
                                                 std::uint8_t coordinate_frame) {
  SetPositionTargetLocalNed sp;
  sp.time_boot_ms = time_boot_ms;
  sp.vx = static_cast<float>(v_mps);  // body FRD forward = body FLU forward
  sp.vy = 0.0F;                       // a differential drive has no lateral velocity
  sp.vz = 0.0F;
  sp.yaw_rate = static_cast<float>(yaw_rate_enu_to_ned(omega_enu_rps));
  sp.type_mask = typemask::kVelYawRate;
  sp.target_system = target_system;
  sp.target_component = target_component;
  sp.coordinate_frame = coordinate_frame;
  return sp;
}

SetPositionTargetLocalNed local_velocity_setpoint(double vx_enu_mps, double vy_enu_mps,
                                                  std::uint8_t target_system,
                                                  std::uint8_t target_component,
                                                  std::uint32_t time_boot_ms) {
  const Vec3 v = enu_to_ned({vx_enu_mps, vy_enu_mps, 0.0});
  SetPositionTargetLocalNed sp;
  sp.time_boot_ms = time_boot_ms;
  sp.vx = static_cast<float>(v.x);
  sp.vy = static_cast<float>(v.y);
  sp.vz = 0.0F;
  sp.type_mask = typemask::kVelocity;
  sp.target_system = target_system;
  sp.target_component = target_component;
  sp.coordinate_frame = frame::kLocalNed;
  return sp;
}

}  // namespace agv::mavlink
