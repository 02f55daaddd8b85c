// Test-only driver of our MAVLink codec for the node-mavlink cross-check
// (tests/interop/mavlink_interop.test.mjs); not part of the product. JSON lines on stdin, one
// answer line each on stdout:
//   {"op":"encode","msg":"heartbeat","sysid":1,"compid":1,"seq":0,"fields":{...}} ->
//   {"hex":"fd..."} (encode may add "sign":{"passphrase":..,"link_id":..,"timestamp":..}; decode
//   "passphrase")
//   {"op":"decode","hex":"fd..."} -> {"frames":[{"msg":..,"msgid":..,"sysid":..,"compid":..,
//                                     "seq":..,"len":..,"fields":{...}}],"stats":{...}}
// Message and field names are node-mavlink's (the MAVLink names: messages in lower case, fields
// in camelCase) so the test compares objects directly. Each message is one list of its members
// (fields_of below), which both directions read. Values by member type: floats are numbers with
// null for NaN (JSON has none; the ODOMETRY covariance "unknown" marker), 64-bit times are decimal
// strings (a JavaScript number cannot hold them), float arrays are arrays, other integers are
// numbers. A field absent from a request keeps the message's default.
#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <variant>
#include <vector>

#include "server/link/mavlink/fence_upload.hpp"
#include "server/link/mavlink/mavlink.hpp"

namespace ml = agv::mavlink;
using nlohmann::json;

namespace {

// ---- One value, by type ---------------------------------------------------------------------

json to_value(float v) { return std::isnan(v) ? json(nullptr) : json(static_cast<double>(v)); }
json to_value(std::uint64_t v) { return std::to_string(v); }
template <class T>
requires std::is_integral_v<T> json to_value(T v) { return v; }
template <std::size_t N>
json to_value(const std::array<float, N>& a) {
  json out = json::array();
  for (float v : a) out.push_back(to_value(v));
  return out;
}

void read_value(const json& j, float& v) {
  v = j.is_null() ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(j.get<double>());
}
void read_value(const json& j, std::uint64_t& v) {
  v = j.is_string() ? std::stoull(j.get<std::string>()) : j.get<std::uint64_t>();
}
template <class T>
requires std::is_integral_v<T>
void read_value(const json& j, T& v) { v = static_cast<T>(j.get<long long>()); }
template <std::size_t N>
void read_value(const json& j, std::array<float, N>& a) {
  for (std::size_t i = 0; i < N && i < j.size(); ++i) read_value(j[i], a[i]);
}

// ---- Fields: a JSON name and where it lives in the message -----------------------------------

/// node-mavlink's name of a MAVLink field: the XML name (ours) in camelCase ("time_boot_ms" ->
/// "timeBootMs").
std::string camel_case(const char* name) {
  std::string out;
  for (bool up = false; *name != '\0'; ++name) {
    if (*name == '_') {
      up = true;
      continue;
    }
    out += up ? static_cast<char>(std::toupper(static_cast<unsigned char>(*name))) : *name;
    up = false;
  }
  return out;
}

/// A whole member carried as one JSON field, named after the member.
template <class M, class T>
struct Field {
  const char* member_name;
  T M::*member;
  std::string json_name() const { return camel_case(member_name); }
  T& in(M& m) const { return m.*member; }
  const T& in(const M& m) const { return m.*member; }
};

/// The Field of member `name` of the message type M in scope.
#define FIELD(name) \
  Field { #name, &M::name }

/// COMMAND_LONG's param[i] carried as its own JSON field: node-mavlink's raw _param1.._param7.
template <std::size_t I>
struct CommandParam {
  std::string json_name() const { return "_param" + std::to_string(I + 1); }
  float& in(ml::CommandLong& m) const { return m.param[I]; }
  const float& in(const ml::CommandLong& m) const { return m.param[I]; }
};

// ---- The messages the tool speaks with their fields, in wire order ---------------------------

template <class M>
struct Type {};

constexpr auto fields_of(Type<ml::Heartbeat>) {
  using M = ml::Heartbeat;
  return std::make_tuple(FIELD(custom_mode), FIELD(type), FIELD(autopilot), FIELD(base_mode),
                         FIELD(system_status), FIELD(mavlink_version));
}
constexpr auto fields_of(Type<ml::CommandLong>) {
  using M = ml::CommandLong;
  return std::make_tuple(CommandParam<0>{}, CommandParam<1>{}, CommandParam<2>{}, CommandParam<3>{},
                         CommandParam<4>{}, CommandParam<5>{}, CommandParam<6>{}, FIELD(command),
                         FIELD(target_system), FIELD(target_component), FIELD(confirmation));
}
constexpr auto fields_of(Type<ml::CommandAck>) {
  using M = ml::CommandAck;
  return std::make_tuple(FIELD(command), FIELD(result), FIELD(progress), FIELD(result_param2),
                         FIELD(target_system), FIELD(target_component));
}
constexpr auto fields_of(Type<ml::LocalPositionNed>) {
  using M = ml::LocalPositionNed;
  return std::make_tuple(FIELD(time_boot_ms), FIELD(x), FIELD(y), FIELD(z), FIELD(vx), FIELD(vy),
                         FIELD(vz));
}
constexpr auto fields_of(Type<ml::Attitude>) {
  using M = ml::Attitude;
  return std::make_tuple(FIELD(time_boot_ms), FIELD(roll), FIELD(pitch), FIELD(yaw),
                         FIELD(rollspeed), FIELD(pitchspeed), FIELD(yawspeed));
}
constexpr auto fields_of(Type<ml::SetPositionTargetLocalNed>) {
  using M = ml::SetPositionTargetLocalNed;
  return std::make_tuple(FIELD(time_boot_ms), FIELD(x), FIELD(y), FIELD(z), FIELD(vx), FIELD(vy),
                         FIELD(vz), FIELD(afx), FIELD(afy), FIELD(afz), FIELD(yaw), FIELD(yaw_rate),
                         FIELD(type_mask), FIELD(target_system), FIELD(target_component),
                         FIELD(coordinate_frame));
}
constexpr auto fields_of(Type<ml::Odometry>) {
  using M = ml::Odometry;
  return std::make_tuple(FIELD(time_usec), FIELD(x), FIELD(y), FIELD(z), FIELD(q), FIELD(vx),
                         FIELD(vy), FIELD(vz), FIELD(rollspeed), FIELD(pitchspeed), FIELD(yawspeed),
                         FIELD(pose_covariance), FIELD(velocity_covariance), FIELD(frame_id),
                         FIELD(child_frame_id), FIELD(reset_counter), FIELD(estimator_type),
                         FIELD(quality));
}
constexpr auto fields_of(Type<ml::MissionCount>) {
  using M = ml::MissionCount;
  return std::make_tuple(FIELD(count), FIELD(target_system), FIELD(target_component),
                         FIELD(mission_type), FIELD(opaque_id));
}
/// MISSION_REQUEST_INT and its deprecated twin MISSION_REQUEST: one layout.
template <class M>
constexpr auto mission_request_fields() {
  return std::make_tuple(FIELD(seq), FIELD(target_system), FIELD(target_component),
                         FIELD(mission_type));
}
constexpr auto fields_of(Type<ml::MissionRequestInt>) {
  return mission_request_fields<ml::MissionRequestInt>();
}
constexpr auto fields_of(Type<ml::MissionRequest>) {
  return mission_request_fields<ml::MissionRequest>();
}
constexpr auto fields_of(Type<ml::MissionItemInt>) {
  using M = ml::MissionItemInt;
  return std::make_tuple(FIELD(param1), FIELD(param2), FIELD(param3), FIELD(param4), FIELD(x),
                         FIELD(y), FIELD(z), FIELD(seq), FIELD(command), FIELD(target_system),
                         FIELD(target_component), FIELD(frame), FIELD(current), FIELD(autocontinue),
                         FIELD(mission_type));
}
constexpr auto fields_of(Type<ml::MissionAck>) {
  using M = ml::MissionAck;
  return std::make_tuple(FIELD(target_system), FIELD(target_component), FIELD(type),
                         FIELD(mission_type), FIELD(opaque_id));
}
constexpr auto fields_of(Type<ml::MissionCurrent>) {
  using M = ml::MissionCurrent;
  return std::make_tuple(FIELD(seq), FIELD(total), FIELD(mission_state), FIELD(mission_mode),
                         FIELD(mission_id), FIELD(fence_id), FIELD(rally_points_id));
}
constexpr auto fields_of(Type<ml::MissionItemReached>) {
  using M = ml::MissionItemReached;
  return std::make_tuple(FIELD(seq));
}
constexpr auto fields_of(Type<ml::SetGpsGlobalOrigin>) {
  using M = ml::SetGpsGlobalOrigin;
  return std::make_tuple(FIELD(latitude), FIELD(longitude), FIELD(altitude), FIELD(target_system),
                         FIELD(time_usec));
}
constexpr auto fields_of(Type<ml::GpsGlobalOrigin>) {
  using M = ml::GpsGlobalOrigin;
  return std::make_tuple(FIELD(latitude), FIELD(longitude), FIELD(altitude), FIELD(time_usec));
}

#undef FIELD

/// The messages with fields_of: the ones the tool encodes and decodes field by field.
template <class M>
concept Described = requires {
  fields_of(Type<M>{});
};

/// The tool's name of a message: its MAVLink name in lower case ("heartbeat").
template <class M>
std::string message_name() {
  std::string name = ml::find_message_info(ml::message_id(ml::Message{M{}}))->name;
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

// ---- Message <-> JSON, by the tables ----------------------------------------------------------

template <class M>
M read_message(const json& fields) {
  M m{};
  const auto read = [&](const auto& field) {
    const std::string name = field.json_name();
    if (fields.contains(name)) read_value(fields[name], field.in(m));
  };
  std::apply([&](const auto&... field) { (read(field), ...); }, fields_of(Type<M>{}));
  return m;
}

/// The message named `name` (message_name) read from `fields`; nullopt for a name the tool does
/// not know.
template <std::size_t I = 0>
std::optional<ml::Message> from_json(const std::string& name, const json& fields) {
  if constexpr (I == std::variant_size_v<ml::Message>) {
    return std::nullopt;
  } else {
    using M = std::variant_alternative_t<I, ml::Message>;
    if constexpr (Described<M>)
      if (name == message_name<M>()) return read_message<M>(fields);
    return from_json<I + 1>(name, fields);
  }
}

struct ToJson {
  template <Described M>
  json operator()(const M& m) const {
    json fields = json::object();
    std::apply(
        [&](const auto&... field) { ((fields[field.json_name()] = to_value(field.in(m))), ...); },
        fields_of(Type<M>{}));
    return {{"msg", message_name<M>()}, {"fields", fields}};
  }
  json operator()(const ml::SysStatus&) const { return {{"msg", "sys_status"}}; }
  json operator()(const ml::RawMessage& m) const { return {{"msg", "raw"}, {"len", m.len}}; }
};

// ---- Requests ---------------------------------------------------------------------------------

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

json encode_request(const json& in) {
  auto m = from_json(in.at("msg").get<std::string>(), in.value("fields", json::object()));
  if (!m) throw std::runtime_error("unknown msg");
  auto frame = ml::encode(*m, static_cast<std::uint8_t>(in.value("sysid", 1)),
                          static_cast<std::uint8_t>(in.value("compid", 1)),
                          static_cast<std::uint8_t>(in.value("seq", 0)),
                          in.value("v1", false) ? ml::Version::v1 : ml::Version::v2);
  if (in.contains("sign")) {  // {"passphrase": .., "link_id": .., "timestamp": ..}
    const auto& sg = in["sign"];
    if (!ml::sign_frame(frame,
                        ml::signing_key_from_passphrase(sg.at("passphrase").get<std::string>()),
                        static_cast<std::uint8_t>(sg.value("link_id", 0)),
                        sg.value("timestamp", std::uint64_t{1})))
      throw std::runtime_error("cannot sign");
  }
  return {{"hex", to_hex(frame)}};
}

json decode_request(const json& in) {
  ml::ParserConfig config;
  if (in.contains("passphrase"))
    config.signing_key = ml::signing_key_from_passphrase(in["passphrase"].get<std::string>());
  ml::Parser parser(config);
  json out;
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
  return out;
}

/// {"op":"fence","origin":[lat_e7, lon_e7, alt_mm],"zones":[{"polygon":[[x,y],...]} |
/// {"circle":[x,y,r]}, "slow": true?]} -> {"frames":[hex...]}: MISSION_COUNT and every item as
/// FenceUpload sends them to vehicle 1/1 (each requested in turn), from 255/190, seq 0, 1, ...
json fence_request(const json& in) {
  std::vector<agv::Zone> zones;
  for (const auto& z : in.at("zones")) {
    agv::Zone zone;
    zone.name = "z" + std::to_string(zones.size());
    if (z.value("slow", false)) zone.kind = agv::ZoneKind::slow;
    if (z.contains("circle")) {
      zone.shape = agv::ZoneCircle{{z["circle"][0], z["circle"][1]}, z["circle"][2]};
    } else {
      agv::ZonePolygon poly;
      for (const auto& p : z.at("polygon")) poly.vertices.push_back({p[0], p[1]});
      zone.shape = poly;
    }
    zones.push_back(std::move(zone));
  }
  const auto& o = in.at("origin");
  const ml::GeoOrigin origin{o[0], o[1], o[2]};
  std::vector<ml::Message> sent;
  const auto send = [&](const ml::Message& m) { sent.push_back(m); };
  agv::FenceUpload upload({}, {});
  const agv::MavlinkTarget to{1, 1};
  upload.start(zones, origin, std::nullopt, to, 0, send);
  if (sent.empty()) throw std::runtime_error(upload.status().detail);
  const auto n = std::get<ml::MissionCount>(sent.front()).count;
  for (std::uint16_t seq = 0; seq < n; ++seq) upload.on_request(seq, 255, 1, to, 0, send);
  json frames = json::array();
  std::uint8_t seq = 0;
  for (const auto& m : sent) frames.push_back(to_hex(ml::encode(m, 255, 190, seq++)));
  return {{"frames", frames}};
}

}  // namespace

int main() {
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    json out;
    try {
      const json in = json::parse(line);
      const std::string op = in.at("op");
      out = op == "encode"  ? encode_request(in)
            : op == "fence" ? fence_request(in)
                            : decode_request(in);
    } catch (const std::exception& e) {
      out = {{"error", e.what()}};
    }
    std::cout << out.dump() << "\n" << std::flush;
  }
  return 0;
}
