// The MAVLink codec: CRC, the message table, encoding, the streaming parser with its counters,
// MAVLink 2 signing and the ENU <-> NED conversions. Mission items and the global conversion:
// mavlink_mission.cpp.
#include "server/link/mavlink/mavlink.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <type_traits>

namespace agv::mavlink {

std::uint16_t crc16_mcrf4xx(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (const std::uint8_t b : bytes) crc = crc_accumulate(b, crc);
  return crc;
}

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
    io(m.time_boot_ms);
    io(m.x);
    io(m.y);
    io(m.z);
    io(m.vx);
    io(m.vy);
    io(m.vz);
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
    io(m.time_boot_ms);
    io(m.x);
    io(m.y);
    io(m.z);
    io(m.vx);
    io(m.vy);
    io(m.vz);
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

std::size_t encode(const Message& msg, std::uint8_t sysid, std::uint8_t compid, std::uint8_t seq,
                   std::span<std::uint8_t> out, Version version) {
  const std::uint32_t id = message_id(msg);
  const MessageInfo* info = find_message_info(id);
  if (info == nullptr) return 0;  // RawMessage of an id we cannot checksum
  if (version == Version::v1 && id > 0xFF) return 0;

  std::array<std::uint8_t, kMaxPayloadLen> payload{};
  std::size_t len = 0;
  if (const auto* raw = std::get_if<RawMessage>(&msg)) {
    len = raw->len;
    std::memcpy(payload.data(), raw->payload.data(), len);
  } else {
    std::visit(
        [&](const auto& m) {
          if constexpr (!std::is_same_v<std::decay_t<decltype(m)>, RawMessage>) {
            Writer w(payload.data());
            fields(w, m);
            len = w.offset();
          }
        },
        msg);
  }
  if (version == Version::v1) {
    len = info->min_len;  // v1: base fields only, never truncated
  } else {
    while (len > 1 && payload[len - 1] == 0) --len;  // v2 truncation, first byte kept
  }

  const std::size_t header = version == Version::v2 ? kHeaderLenV2 : kHeaderLenV1;
  const std::size_t total = header + len + kChecksumLen;
  if (out.size() < total) return 0;
  std::size_t i = 0;
  if (version == Version::v2) {
    out[i++] = kMagicV2;
    out[i++] = static_cast<std::uint8_t>(len);
    out[i++] = 0;  // incompat_flags: unsigned
    out[i++] = 0;  // compat_flags
    out[i++] = seq;
    out[i++] = sysid;
    out[i++] = compid;
    out[i++] = static_cast<std::uint8_t>(id);
    out[i++] = static_cast<std::uint8_t>(id >> 8);
    out[i++] = static_cast<std::uint8_t>(id >> 16);
  } else {
    out[i++] = kMagicV1;
    out[i++] = static_cast<std::uint8_t>(len);
    out[i++] = seq;
    out[i++] = sysid;
    out[i++] = compid;
    out[i++] = static_cast<std::uint8_t>(id);
  }
  std::memcpy(out.data() + i, payload.data(), len);
  i += len;
  // The CRC covers everything after the magic, then CRC_EXTRA.
  std::uint16_t crc = crc16_mcrf4xx(out.subspan(1, i - 1));
  crc = crc_accumulate(info->crc_extra, crc);
  out[i++] = static_cast<std::uint8_t>(crc & 0xFF);
  out[i++] = static_cast<std::uint8_t>(crc >> 8);
  return i;
}

std::vector<std::uint8_t> encode(const Message& msg, std::uint8_t sysid, std::uint8_t compid,
                                 std::uint8_t seq, Version version) {
  std::vector<std::uint8_t> out(kMaxFrameLen);
  out.resize(encode(msg, sysid, compid, seq, std::span<std::uint8_t>(out), version));
  return out;
}

namespace {

enum class HeaderCheck { ok, incomplete, bad_incompat_flags };

/// The header of the candidate frame at f[0] (a magic byte): its fields, its header length and
/// the frame's total length (signature included), checked to fit in `f`.
HeaderCheck read_header(std::span<const std::uint8_t> f, FrameHeader& h, std::size_t& header_len,
                        std::size_t& total) {
  const std::size_t avail = f.size();
  if (f[0] == kMagicV2) {
    if (avail < kHeaderLenV2 + kChecksumLen) return HeaderCheck::incomplete;
    h.version = Version::v2;
    h.len = f[1];
    h.incompat_flags = f[2];
    h.compat_flags = f[3];
    h.seq = f[4];
    h.sysid = f[5];
    h.compid = f[6];
    h.msgid = static_cast<std::uint32_t>(f[7]) | (static_cast<std::uint32_t>(f[8]) << 8) |
              (static_cast<std::uint32_t>(f[9]) << 16);
    if ((h.incompat_flags & ~kIflagSigned) != 0) return HeaderCheck::bad_incompat_flags;
    header_len = kHeaderLenV2;
    total = header_len + h.len + kChecksumLen +
            ((h.incompat_flags & kIflagSigned) != 0 ? kSignatureLen : 0);
  } else {
    if (avail < kHeaderLenV1 + kChecksumLen) return HeaderCheck::incomplete;
    h.version = Version::v1;
    h.len = f[1];
    h.seq = f[2];
    h.sysid = f[3];
    h.compid = f[4];
    h.msgid = f[5];
    header_len = kHeaderLenV1;
    total = header_len + h.len + kChecksumLen;
  }
  return avail < total ? HeaderCheck::incomplete : HeaderCheck::ok;
}

/// The CRC covers everything after the magic, then CRC_EXTRA; it follows the payload, LSB first.
bool crc_matches(std::span<const std::uint8_t> f, std::size_t header_len, std::size_t len,
                 std::uint8_t crc_extra) {
  std::uint16_t crc = crc16_mcrf4xx(f.subspan(1, header_len - 1 + len));
  crc = crc_accumulate(crc_extra, crc);
  const std::size_t at = header_len + len;
  return crc == static_cast<std::uint16_t>(f[at] | (f[at + 1] << 8));
}

}  // namespace

std::optional<Frame> Parser::next(std::span<const std::uint8_t> d, std::size_t& pos) {
  const std::size_t n = d.size();
  while (pos < n) {
    const std::uint8_t magic = d[pos];
    if (magic != kMagicV2 && magic != kMagicV1) {
      ++stats_.garbage_bytes;
      ++pos;
      continue;
    }
    const std::size_t start = pos;
    // A rejected candidate costs its magic byte as garbage; the scan resumes right after it, so
    // a real frame hidden behind a false magic is still found.
    const auto reject = [&](std::uint64_t& counter) {
      ++counter;
      ++stats_.garbage_bytes;
      pos = start + 1;
    };

    FrameHeader h;
    std::size_t header_len = 0;
    std::size_t total = 0;
    switch (read_header(d.subspan(start), h, header_len, total)) {
      case HeaderCheck::incomplete:
        reject(stats_.incomplete);
        continue;
      case HeaderCheck::bad_incompat_flags:
        reject(stats_.bad_incompat_flags);
        continue;
      case HeaderCheck::ok:
        break;
    }

    const MessageInfo* info = find_message_info(h.msgid);
    if (info == nullptr) {
      // Without CRC_EXTRA the frame cannot be verified. Skip its whole length:
      // vehicles stream many ids we do not know, and their payload bytes are not garbage.
      ++stats_.unknown_ids;
      pos = start + total;
      continue;
    }
    if (!crc_matches(d.subspan(start), header_len, h.len, info->crc_extra)) {
      reject(stats_.crc_errors);
      continue;
    }
    pos = start + total;  // a real frame (valid CRC) from here on: skipped whole if refused
    if (!signing_admits(d.subspan(start, total), h)) continue;
    if (h.version == Version::v1 && !config_.accept_v1) {
      ++stats_.v1_rejected;
      continue;
    }
    auto msg = decode_payload(h.msgid, d.subspan(start + header_len, h.len));
    ++stats_.frames_ok;
    if (h.version == Version::v1) ++stats_.v1_frames;
    if (h.len < info->len) ++stats_.truncated;
    if (h.len > info->len) ++stats_.extended;
    track_seq(h);
    return Frame{h, *msg};
  }
  return std::nullopt;
}

std::vector<Frame> Parser::parse_datagram(std::span<const std::uint8_t> datagram) {
  std::vector<Frame> frames;
  parse_datagram(datagram, [&](const Frame& f) { frames.push_back(f); });
  return frames;
}

void Parser::track_seq(const FrameHeader& h) {
  LinkSeq* link = nullptr;
  if (last_link_ < links_.size() && links_[last_link_].sysid == h.sysid &&
      links_[last_link_].compid == h.compid) {
    link = &links_[last_link_];
  } else {
    for (std::size_t i = 0; i < links_.size(); ++i) {
      if (links_[i].sysid == h.sysid && links_[i].compid == h.compid) {
        link = &links_[i];
        last_link_ = i;
        break;
      }
    }
  }
  if (link == nullptr) {
    links_.push_back({h.sysid, h.compid, h.seq, 1, 0});
    last_link_ = links_.size() - 1;
    return;
  }
  // As the C library's packet_rx_drop_count: the gap modulo 256 counts as lost, so a repeated
  // or reordered frame counts as a large loss (MAVLink has no reordering over one link).
  const auto gap = static_cast<std::uint8_t>(h.seq - link->last_seq - 1);
  link->lost += gap;
  stats_.lost += gap;
  link->last_seq = h.seq;
  ++link->frames;
}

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

namespace agv::mavlink {

namespace {
constexpr std::array<std::uint32_t, 64> kSha256K = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

constexpr std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

void sha256_block(std::array<std::uint32_t, 8>& h, const std::uint8_t* p) {
  std::array<std::uint32_t, 64> w{};
  for (std::size_t i = 0; i < 16; ++i)
    w[i] = (static_cast<std::uint32_t>(p[4 * i]) << 24) |
           (static_cast<std::uint32_t>(p[4 * i + 1]) << 16) |
           (static_cast<std::uint32_t>(p[4 * i + 2]) << 8) |
           static_cast<std::uint32_t>(p[4 * i + 3]);
  for (std::size_t i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
  for (std::size_t i = 0; i < 64; ++i) {
    const std::uint32_t t1 =
        k + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + kSha256K[i] + w[i];
    const std::uint32_t t2 =
        (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
    k = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += k;
}
}  // namespace

std::array<std::uint8_t, 32> sha256(std::span<const std::uint8_t> bytes) {
  std::array<std::uint32_t, 8> h = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::size_t i = 0;
  for (; i + 64 <= bytes.size(); i += 64) sha256_block(h, bytes.data() + i);
  // Padding: 0x80, zeros, the bit length big-endian in the last 8 bytes (one or two blocks).
  std::array<std::uint8_t, 128> tail{};
  const std::size_t rest = bytes.size() - i;
  for (std::size_t j = 0; j < rest; ++j) tail[j] = bytes[i + j];
  tail[rest] = 0x80;
  const std::size_t blocks = rest + 1 + 8 <= 64 ? 1 : 2;
  const std::uint64_t bits = static_cast<std::uint64_t>(bytes.size()) * 8;
  for (std::size_t j = 0; j < 8; ++j)
    tail[blocks * 64 - 1 - j] = static_cast<std::uint8_t>(bits >> (8 * j));
  for (std::size_t b = 0; b < blocks; ++b) sha256_block(h, tail.data() + 64 * b);
  std::array<std::uint8_t, 32> out{};
  for (std::size_t j = 0; j < 8; ++j)
    for (std::size_t k = 0; k < 4; ++k)
      out[4 * j + k] = static_cast<std::uint8_t>(h[j] >> (24 - 8 * k));
  return out;
}

SigningKey signing_key_from_passphrase(std::string_view passphrase) {
  std::vector<std::uint8_t> b(passphrase.begin(), passphrase.end());
  return sha256(b);
}

namespace {
/// First 48 bits of SHA-256(key ‖ frame[0, n − 6)), the signed part.
std::array<std::uint8_t, 6> signature_of(std::span<const std::uint8_t> frame_without_sig,
                                         const SigningKey& key) {
  std::vector<std::uint8_t> buf(key.begin(), key.end());
  buf.insert(buf.end(), frame_without_sig.begin(), frame_without_sig.end());
  const auto digest = sha256(buf);
  std::array<std::uint8_t, 6> sig{};
  for (std::size_t i = 0; i < 6; ++i) sig[i] = digest[i];
  return sig;
}
}  // namespace

bool sign_frame(std::vector<std::uint8_t>& f, const SigningKey& key, std::uint8_t link_id,
                std::uint64_t timestamp) {
  if (f.size() < kHeaderLenV2 + kChecksumLen || f[0] != kMagicV2 ||
      f.size() != kHeaderLenV2 + f[1] + kChecksumLen)
    return false;
  const std::uint32_t id =
      f[7] | (static_cast<std::uint32_t>(f[8]) << 8) | (static_cast<std::uint32_t>(f[9]) << 16);
  const MessageInfo* info = find_message_info(id);
  if (info == nullptr) return false;
  f[2] = static_cast<std::uint8_t>(f[2] | kIflagSigned);
  const std::size_t crc_at = kHeaderLenV2 + f[1];
  std::uint16_t crc = crc16_mcrf4xx(std::span<const std::uint8_t>(f).subspan(1, crc_at - 1));
  crc = crc_accumulate(info->crc_extra, crc);
  f[crc_at] = static_cast<std::uint8_t>(crc & 0xFF);
  f[crc_at + 1] = static_cast<std::uint8_t>(crc >> 8);
  f.push_back(link_id);
  for (std::size_t i = 0; i < 6; ++i) f.push_back(static_cast<std::uint8_t>(timestamp >> (8 * i)));
  const auto sig = signature_of(f, key);
  f.insert(f.end(), sig.begin(), sig.end());
  return true;
}

bool Parser::signing_admits(std::span<const std::uint8_t> frame, const FrameHeader& h) {
  if ((h.incompat_flags & kIflagSigned) != 0) {
    if (!config_.signing_key) {  // no key configured: a signed frame is skipped, never trusted
      ++stats_.signed_skipped;
      return false;
    }
    if (!verify_signature(frame, h)) return false;  // a wrong or replayed signature
    ++stats_.signed_ok;
    return true;
  }
  if (config_.signing_key && !config_.accept_unsigned) {
    ++stats_.unsigned_rejected;  // v1 frames are never signed: rejected too
    return false;
  }
  return true;
}

bool Parser::verify_signature(std::span<const std::uint8_t> frame, const FrameHeader& h) {
  const std::span<const std::uint8_t> signed_part = frame.first(frame.size() - 6);
  const auto want = signature_of(signed_part, *config_.signing_key);
  // Constant-time compare: a forger learns nothing from the timing.
  std::uint8_t diff = 0;
  for (std::size_t i = 0; i < 6; ++i)
    diff = static_cast<std::uint8_t>(diff | (want[i] ^ frame[frame.size() - 6 + i]));
  if (diff != 0) {
    ++stats_.bad_signatures;
    return false;
  }
  const std::size_t at = frame.size() - kSignatureLen;
  const std::uint8_t link_id = frame[at];
  std::uint64_t ts = 0;
  for (std::size_t i = 0; i < 6; ++i)
    ts |= static_cast<std::uint64_t>(frame[at + 1 + i]) << (8 * i);
  // Replay rule of MAVLink 2 signing: per (sysid, compid, link_id) stream the timestamp must
  // grow. A new stream is accepted at any timestamp (we keep no wall-clock signing time).
  for (auto& s : sign_streams_) {
    if (s.sysid == h.sysid && s.compid == h.compid && s.link_id == link_id) {
      if (ts <= s.timestamp) {
        ++stats_.replayed;
        return false;
      }
      s.timestamp = ts;
      return true;
    }
  }
  if (sign_streams_.size() < 256) sign_streams_.push_back({h.sysid, h.compid, link_id, ts});
  return true;
}

}  // namespace agv::mavlink
