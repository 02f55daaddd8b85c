// Test-only driver of our MAVLink codec for the node-mavlink cross-check
// (tests/interop/mavlink_interop.test.mjs); not part of the product. JSON lines on stdin, one
// answer line each on stdout:
//   {"op":"encode","msg":"heartbeat","sysid":1,"compid":1,"seq":0,"fields":{...}} ->
//   {"hex":"fd..."} (encode may add "sign":{"passphrase":..,"link_id":..,"timestamp":..}; decode
//   "passphrase")
//   {"op":"decode","hex":"fd..."} -> {"frames":[{"msg":..,"msgid":..,"sysid":..,"compid":..,
//                                     "seq":..,"len":..,"fields":{...}}],"stats":{...}}
// Field names are node-mavlink's (camelCase) so the test compares objects directly. JSON has no
// NaN: null stands for NaN in float fields (the ODOMETRY covariance "unknown" marker).
#include <cmath>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "server/link/mavlink/mavlink.hpp"

namespace ml = agv::mavlink;
using nlohmann::json;

namespace {

float f32(const json& j, const char* k) {
  if (!j.contains(k) || j[k].is_null())
    return j.contains(k) ? std::numeric_limits<float>::quiet_NaN() : 0.0F;
  return static_cast<float>(j[k].get<double>());
}
template <class T>
T uint_of(const json& j, const char* k) {
  return j.contains(k) ? static_cast<T>(j[k].get<long long>()) : T{};
}
json num(float v) { return std::isnan(v) ? json(nullptr) : json(static_cast<double>(v)); }
template <std::size_t N>
json arr(const std::array<float, N>& a) {
  json out = json::array();
  for (float v : a) out.push_back(num(v));
  return out;
}
template <std::size_t N>
void read_arr(const json& j, const char* k, std::array<float, N>& a) {
  if (!j.contains(k)) return;
  for (std::size_t i = 0; i < N && i < j[k].size(); ++i)
    a[i] = j[k][i].is_null() ? std::numeric_limits<float>::quiet_NaN()
                             : static_cast<float>(j[k][i].get<double>());
}

std::optional<ml::Message> from_json(const std::string& name, const json& f) {
  if (name == "heartbeat") {
    ml::Heartbeat m;
    m.custom_mode = uint_of<std::uint32_t>(f, "customMode");
    m.type = uint_of<std::uint8_t>(f, "type");
    m.autopilot = uint_of<std::uint8_t>(f, "autopilot");
    m.base_mode = uint_of<std::uint8_t>(f, "baseMode");
    m.system_status = uint_of<std::uint8_t>(f, "systemStatus");
    m.mavlink_version =
        f.contains("mavlinkVersion") ? uint_of<std::uint8_t>(f, "mavlinkVersion") : 3;
    return m;
  }
  if (name == "command_long") {
    ml::CommandLong m;
    for (int i = 0; i < 7; ++i)
      m.param[static_cast<std::size_t>(i)] = f32(f, ("_param" + std::to_string(i + 1)).c_str());
    m.command = uint_of<std::uint16_t>(f, "command");
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    m.confirmation = uint_of<std::uint8_t>(f, "confirmation");
    return m;
  }
  if (name == "command_ack") {
    ml::CommandAck m;
    m.command = uint_of<std::uint16_t>(f, "command");
    m.result = uint_of<std::uint8_t>(f, "result");
    m.progress = uint_of<std::uint8_t>(f, "progress");
    m.result_param2 = uint_of<std::int32_t>(f, "resultParam2");
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    return m;
  }
  if (name == "local_position_ned") {
    ml::LocalPositionNed m;
    m.time_boot_ms = uint_of<std::uint32_t>(f, "timeBootMs");
    m.x = f32(f, "x");
    m.y = f32(f, "y");
    m.z = f32(f, "z");
    m.vx = f32(f, "vx");
    m.vy = f32(f, "vy");
    m.vz = f32(f, "vz");
    return m;
  }
  if (name == "attitude") {
    ml::Attitude m;
    m.time_boot_ms = uint_of<std::uint32_t>(f, "timeBootMs");
    m.roll = f32(f, "roll");
    m.pitch = f32(f, "pitch");
    m.yaw = f32(f, "yaw");
    m.rollspeed = f32(f, "rollspeed");
    m.pitchspeed = f32(f, "pitchspeed");
    m.yawspeed = f32(f, "yawspeed");
    return m;
  }
  if (name == "set_position_target_local_ned") {
    ml::SetPositionTargetLocalNed m;
    m.time_boot_ms = uint_of<std::uint32_t>(f, "timeBootMs");
    m.x = f32(f, "x");
    m.y = f32(f, "y");
    m.z = f32(f, "z");
    m.vx = f32(f, "vx");
    m.vy = f32(f, "vy");
    m.vz = f32(f, "vz");
    m.afx = f32(f, "afx");
    m.afy = f32(f, "afy");
    m.afz = f32(f, "afz");
    m.yaw = f32(f, "yaw");
    m.yaw_rate = f32(f, "yawRate");
    m.type_mask = uint_of<std::uint16_t>(f, "typeMask");
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    m.coordinate_frame = uint_of<std::uint8_t>(f, "coordinateFrame");
    return m;
  }
  if (name == "odometry") {
    ml::Odometry m;
    m.time_usec = f.contains("timeUsec")
                      ? std::stoull(f["timeUsec"].is_string()
                                        ? f["timeUsec"].get<std::string>()
                                        : std::to_string(f["timeUsec"].get<unsigned long long>()))
                      : 0;
    m.x = f32(f, "x");
    m.y = f32(f, "y");
    m.z = f32(f, "z");
    read_arr(f, "q", m.q);
    m.vx = f32(f, "vx");
    m.vy = f32(f, "vy");
    m.vz = f32(f, "vz");
    m.rollspeed = f32(f, "rollspeed");
    m.pitchspeed = f32(f, "pitchspeed");
    m.yawspeed = f32(f, "yawspeed");
    read_arr(f, "poseCovariance", m.pose_covariance);
    read_arr(f, "velocityCovariance", m.velocity_covariance);
    m.frame_id = uint_of<std::uint8_t>(f, "frameId");
    m.child_frame_id = uint_of<std::uint8_t>(f, "childFrameId");
    m.reset_counter = uint_of<std::uint8_t>(f, "resetCounter");
    m.estimator_type = uint_of<std::uint8_t>(f, "estimatorType");
    m.quality = f.contains("quality") ? static_cast<std::int8_t>(f["quality"].get<int>()) : 0;
    return m;
  }
  if (name == "mission_count") {
    ml::MissionCount m;
    m.count = uint_of<std::uint16_t>(f, "count");
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    m.mission_type = uint_of<std::uint8_t>(f, "missionType");
    m.opaque_id = uint_of<std::uint32_t>(f, "opaqueId");
    return m;
  }
  if (name == "mission_request_int" || name == "mission_request") {
    const auto seq = uint_of<std::uint16_t>(f, "seq");
    const auto ts = uint_of<std::uint8_t>(f, "targetSystem"),
               tc = uint_of<std::uint8_t>(f, "targetComponent");
    const auto mt = uint_of<std::uint8_t>(f, "missionType");
    if (name == "mission_request") return ml::MissionRequest{seq, ts, tc, mt};
    return ml::MissionRequestInt{seq, ts, tc, mt};
  }
  if (name == "mission_item_int") {
    ml::MissionItemInt m;
    m.param1 = f32(f, "param1");
    m.param2 = f32(f, "param2");
    m.param3 = f32(f, "param3");
    m.param4 = f32(f, "param4");
    m.x = uint_of<std::int32_t>(f, "x");
    m.y = uint_of<std::int32_t>(f, "y");
    m.z = f32(f, "z");
    m.seq = uint_of<std::uint16_t>(f, "seq");
    m.command = uint_of<std::uint16_t>(f, "command");
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    m.frame = uint_of<std::uint8_t>(f, "frame");
    m.current = uint_of<std::uint8_t>(f, "current");
    m.autocontinue = uint_of<std::uint8_t>(f, "autocontinue");
    m.mission_type = uint_of<std::uint8_t>(f, "missionType");
    return m;
  }
  if (name == "mission_ack") {
    ml::MissionAck m;
    m.target_system = uint_of<std::uint8_t>(f, "targetSystem");
    m.target_component = uint_of<std::uint8_t>(f, "targetComponent");
    m.type = uint_of<std::uint8_t>(f, "type");
    m.mission_type = uint_of<std::uint8_t>(f, "missionType");
    m.opaque_id = uint_of<std::uint32_t>(f, "opaqueId");
    return m;
  }
  if (name == "mission_current") {
    ml::MissionCurrent m;
    m.seq = uint_of<std::uint16_t>(f, "seq");
    m.total = uint_of<std::uint16_t>(f, "total");
    m.mission_state = uint_of<std::uint8_t>(f, "missionState");
    m.mission_mode = uint_of<std::uint8_t>(f, "missionMode");
    m.mission_id = uint_of<std::uint32_t>(f, "missionId");
    m.fence_id = uint_of<std::uint32_t>(f, "fenceId");
    m.rally_points_id = uint_of<std::uint32_t>(f, "rallyPointsId");
    return m;
  }
  if (name == "mission_item_reached")
    return ml::MissionItemReached{uint_of<std::uint16_t>(f, "seq")};
  if (name == "set_gps_global_origin" || name == "gps_global_origin") {
    const std::uint64_t t =
        f.contains("timeUsec")
            ? std::stoull(f["timeUsec"].is_string()
                              ? f["timeUsec"].get<std::string>()
                              : std::to_string(f["timeUsec"].get<unsigned long long>()))
            : 0;
    const auto lat = uint_of<std::int32_t>(f, "latitude"),
               lon = uint_of<std::int32_t>(f, "longitude");
    const auto alt = uint_of<std::int32_t>(f, "altitude");
    if (name == "gps_global_origin") return ml::GpsGlobalOrigin{lat, lon, alt, t};
    return ml::SetGpsGlobalOrigin{lat, lon, alt, uint_of<std::uint8_t>(f, "targetSystem"), t};
  }
  return std::nullopt;
}

struct ToJson {
  json operator()(const ml::Heartbeat& m) const {
    return {{"msg", "heartbeat"},
            {"fields",
             {{"customMode", m.custom_mode},
              {"type", m.type},
              {"autopilot", m.autopilot},
              {"baseMode", m.base_mode},
              {"systemStatus", m.system_status},
              {"mavlinkVersion", m.mavlink_version}}}};
  }
  json operator()(const ml::CommandLong& m) const {
    json f = {{"command", m.command},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"confirmation", m.confirmation}};
    for (int i = 0; i < 7; ++i)
      f["_param" + std::to_string(i + 1)] = num(m.param[static_cast<std::size_t>(i)]);
    return {{"msg", "command_long"}, {"fields", f}};
  }
  json operator()(const ml::CommandAck& m) const {
    return {{"msg", "command_ack"},
            {"fields",
             {{"command", m.command},
              {"result", m.result},
              {"progress", m.progress},
              {"resultParam2", m.result_param2},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component}}}};
  }
  json operator()(const ml::LocalPositionNed& m) const {
    return {{"msg", "local_position_ned"},
            {"fields",
             {{"timeBootMs", m.time_boot_ms},
              {"x", num(m.x)},
              {"y", num(m.y)},
              {"z", num(m.z)},
              {"vx", num(m.vx)},
              {"vy", num(m.vy)},
              {"vz", num(m.vz)}}}};
  }
  json operator()(const ml::Attitude& m) const {
    return {{"msg", "attitude"},
            {"fields",
             {{"timeBootMs", m.time_boot_ms},
              {"roll", num(m.roll)},
              {"pitch", num(m.pitch)},
              {"yaw", num(m.yaw)},
              {"rollspeed", num(m.rollspeed)},
              {"pitchspeed", num(m.pitchspeed)},
              {"yawspeed", num(m.yawspeed)}}}};
  }
  json operator()(const ml::SetPositionTargetLocalNed& m) const {
    return {{"msg", "set_position_target_local_ned"},
            {"fields",
             {{"timeBootMs", m.time_boot_ms},
              {"x", num(m.x)},
              {"y", num(m.y)},
              {"z", num(m.z)},
              {"vx", num(m.vx)},
              {"vy", num(m.vy)},
              {"vz", num(m.vz)},
              {"afx", num(m.afx)},
              {"afy", num(m.afy)},
              {"afz", num(m.afz)},
              {"yaw", num(m.yaw)},
              {"yawRate", num(m.yaw_rate)},
              {"typeMask", m.type_mask},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"coordinateFrame", m.coordinate_frame}}}};
  }
  json operator()(const ml::Odometry& m) const {
    return {{"msg", "odometry"},
            {"fields",
             {{"timeUsec", std::to_string(m.time_usec)},
              {"x", num(m.x)},
              {"y", num(m.y)},
              {"z", num(m.z)},
              {"q", arr(m.q)},
              {"vx", num(m.vx)},
              {"vy", num(m.vy)},
              {"vz", num(m.vz)},
              {"rollspeed", num(m.rollspeed)},
              {"pitchspeed", num(m.pitchspeed)},
              {"yawspeed", num(m.yawspeed)},
              {"poseCovariance", arr(m.pose_covariance)},
              {"velocityCovariance", arr(m.velocity_covariance)},
              {"frameId", m.frame_id},
              {"childFrameId", m.child_frame_id},
              {"resetCounter", m.reset_counter},
              {"estimatorType", m.estimator_type},
              {"quality", m.quality}}}};
  }
  json operator()(const ml::MissionCount& m) const {
    return {{"msg", "mission_count"},
            {"fields",
             {{"count", m.count},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"missionType", m.mission_type},
              {"opaqueId", m.opaque_id}}}};
  }
  json operator()(const ml::MissionRequestInt& m) const {
    return {{"msg", "mission_request_int"},
            {"fields",
             {{"seq", m.seq},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"missionType", m.mission_type}}}};
  }
  json operator()(const ml::MissionRequest& m) const {
    return {{"msg", "mission_request"},
            {"fields",
             {{"seq", m.seq},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"missionType", m.mission_type}}}};
  }
  json operator()(const ml::MissionItemInt& m) const {
    return {{"msg", "mission_item_int"},
            {"fields",
             {{"param1", num(m.param1)},
              {"param2", num(m.param2)},
              {"param3", num(m.param3)},
              {"param4", num(m.param4)},
              {"x", m.x},
              {"y", m.y},
              {"z", num(m.z)},
              {"seq", m.seq},
              {"command", m.command},
              {"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"frame", m.frame},
              {"current", m.current},
              {"autocontinue", m.autocontinue},
              {"missionType", m.mission_type}}}};
  }
  json operator()(const ml::MissionAck& m) const {
    return {{"msg", "mission_ack"},
            {"fields",
             {{"targetSystem", m.target_system},
              {"targetComponent", m.target_component},
              {"type", m.type},
              {"missionType", m.mission_type},
              {"opaqueId", m.opaque_id}}}};
  }
  json operator()(const ml::MissionCurrent& m) const {
    return {{"msg", "mission_current"},
            {"fields",
             {{"seq", m.seq},
              {"total", m.total},
              {"missionState", m.mission_state},
              {"missionMode", m.mission_mode},
              {"missionId", m.mission_id},
              {"fenceId", m.fence_id},
              {"rallyPointsId", m.rally_points_id}}}};
  }
  json operator()(const ml::SetGpsGlobalOrigin& m) const {
    return {{"msg", "set_gps_global_origin"},
            {"fields",
             {{"latitude", m.latitude},
              {"longitude", m.longitude},
              {"altitude", m.altitude},
              {"targetSystem", m.target_system},
              {"timeUsec", std::to_string(m.time_usec)}}}};
  }
  json operator()(const ml::GpsGlobalOrigin& m) const {
    return {{"msg", "gps_global_origin"},
            {"fields",
             {{"latitude", m.latitude},
              {"longitude", m.longitude},
              {"altitude", m.altitude},
              {"timeUsec", std::to_string(m.time_usec)}}}};
  }
  json operator()(const ml::MissionItemReached& m) const {
    return {{"msg", "mission_item_reached"}, {"fields", {{"seq", m.seq}}}};
  }
  json operator()(const ml::SysStatus&) const { return {{"msg", "sys_status"}}; }
  json operator()(const ml::RawMessage& m) const { return {{"msg", "raw"}, {"len", m.len}}; }
};

std::string to_hex(const std::vector<std::uint8_t>& b) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (auto c : b) {
    s += d[c >> 4];
    s += d[c & 15];
  }
  return s;
}
std::vector<std::uint8_t> from_hex(const std::string& s) {
  std::vector<std::uint8_t> b;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    b.push_back(static_cast<std::uint8_t>(std::stoul(s.substr(i, 2), nullptr, 16)));
  return b;
}

}  // namespace

int main() {
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    json out;
    try {
      const json in = json::parse(line);
      if (in.at("op") == "encode") {
        auto m = from_json(in.at("msg").get<std::string>(), in.value("fields", json::object()));
        if (!m) throw std::runtime_error("unknown msg");
        const auto bytes = ml::encode(*m, static_cast<std::uint8_t>(in.value("sysid", 1)),
                                      static_cast<std::uint8_t>(in.value("compid", 1)),
                                      static_cast<std::uint8_t>(in.value("seq", 0)),
                                      in.value("v1", false) ? ml::Version::v1 : ml::Version::v2);
        auto frame = bytes;
        if (in.contains("sign")) {  // {"passphrase": .., "link_id": .., "timestamp": ..}
          const auto& sg = in["sign"];
          if (!ml::sign_frame(
                  frame, ml::signing_key_from_passphrase(sg.at("passphrase").get<std::string>()),
                  static_cast<std::uint8_t>(sg.value("link_id", 0)),
                  sg.value("timestamp", std::uint64_t{1})))
            throw std::runtime_error("cannot sign");
        }
        out["hex"] = to_hex(frame);
      } else {
        ml::ParserConfig config;
        if (in.contains("passphrase"))
          config.signing_key = ml::signing_key_from_passphrase(in["passphrase"].get<std::string>());
        ml::Parser parser(config);
        out["frames"] = json::array();
        parser.parse_datagram(from_hex(in.at("hex").get<std::string>()), [&](const ml::Frame& f) {
          json j = std::visit(ToJson{}, f.message);
          j["msgid"] = f.header.msgid;
          j["sysid"] = f.header.sysid;
          j["compid"] = f.header.compid;
          j["seq"] = f.header.seq;
          j["len"] = f.header.len;
          j["v1"] = f.header.version == ml::Version::v1;
          out["frames"].push_back(j);
        });
        const auto& s = parser.stats();
        out["stats"] = {{"frames_ok", s.frames_ok},           {"crc_errors", s.crc_errors},
                        {"garbage_bytes", s.garbage_bytes},   {"unknown_ids", s.unknown_ids},
                        {"signed_skipped", s.signed_skipped}, {"signed_ok", s.signed_ok},
                        {"bad_signatures", s.bad_signatures}};
      }
    } catch (const std::exception& e) {
      out = {{"error", e.what()}};
    }
    std::cout << out.dump() << "\n" << std::flush;
  }
  return 0;
}
