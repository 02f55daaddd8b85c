#include "server/link/json/json_udp.hpp"
#include "server/core/clock.hpp"
#include "server/core/json_depth.hpp"
#include "server/core/json_parse.hpp"

#include <chrono>
#include <cmath>
#include <random>
#include <set>

#include <nlohmann/json.hpp>

namespace agv::json_udp {

namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr std::size_t kMaxBodies = 32;  // a 1200-byte datagram holds at most ~8 anyway
constexpr std::size_t kMaxWaypoints = 64;
constexpr std::size_t kMaxNeighbours = 16;
constexpr std::size_t kMaxStatus = 128;

// Each reader returns false and sets *err naming the field ("bodies[1].position.x: ...").
class Reader {
 public:
  std::string err;

  bool fail(const std::string& path, const std::string& why) {
    err = path + ": " + why;
    return false;
  }

  const json* member(const json& obj, const char* key) {
    auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  bool object(const json& obj, const char* key, const std::string& path, const json** out,
              bool required = true) {
    *out = member(obj, key);
    if (!*out) return required ? fail(path + key, "missing") : true;
    if (!(*out)->is_object()) return fail(path + key, "must be an object");
    return true;
  }

  bool number(const json& obj, const char* key, const std::string& path, double lo, double hi,
              double* out, bool required = true) {
    const json* v = member(obj, key);
    if (!v) return required ? fail(path + key, "missing") : true;
    if (!v->is_number()) return fail(path + key, "must be a number");
    const double d = v->get<double>();
    if (!std::isfinite(d)) return fail(path + key, "must be finite");
    if (d < lo || d > hi)
      return fail(path + key, "out of range [" + fmt(lo) + ", " + fmt(hi) + "]");
    *out = d;
    return true;
  }

  bool integer(const json& obj, const char* key, const std::string& path, std::uint64_t lo,
               std::uint64_t hi, std::uint64_t* out) {
    const json* v = member(obj, key);
    if (!v) return fail(path + key, "missing");
    if (!v->is_number_integer()) return fail(path + key, "must be an integer");
    if (!v->is_number_unsigned()) return fail(path + key, "must not be negative");
    const std::uint64_t u = v->get<std::uint64_t>();
    if (u < lo || u > hi)
      return fail(path + key,
                  "out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    *out = u;
    return true;
  }

  bool string(const json& obj, const char* key, const std::string& path, std::size_t max_len,
              std::string* out, bool required = true, bool allow_empty = false) {
    const json* v = member(obj, key);
    if (!v) return required ? fail(path + key, "missing") : true;
    if (!v->is_string()) return fail(path + key, "must be a string");
    const auto& s = v->get_ref<const std::string&>();
    if (s.empty() && !allow_empty) return fail(path + key, "must not be empty");
    if (s.size() > max_len)
      return fail(path + key, "longer than " + std::to_string(max_len) + " bytes");
    *out = s;
    return true;
  }

  bool name(const json& obj, const char* key, const std::string& path, std::string* out) {
    return string(obj, key, path, kMaxName, out);
  }

  bool vec2(const json& v, const std::string& path, Vec2* out) {
    if (!v.is_object()) return fail(path, "must be an object");
    return number(v, "x", path + ".", -kMaxPosition_m, kMaxPosition_m, &out->x) &&
           number(v, "y", path + ".", -kMaxPosition_m, kMaxPosition_m, &out->y);
  }

  bool body(const json& b, const std::string& path, BodyState* out) {
    if (!b.is_object()) return fail(path, "must be an object");
    const std::string p = path + ".";
    if (!name(b, "name", p, &out->name)) return false;
    const json* pos = nullptr;
    if (!object(b, "position", p, &pos)) return false;
    const std::string pp = p + "position.";
    if (!number(*pos, "x", pp, -kMaxPosition_m, kMaxPosition_m, &out->position.x) ||
        !number(*pos, "y", pp, -kMaxPosition_m, kMaxPosition_m, &out->position.y) ||
        !number(*pos, "z", pp, -kMaxPosition_m, kMaxPosition_m, &out->position.z, false))
      return false;
    const json* ori = nullptr;
    if (!object(b, "orientation", p, &ori)) return false;
    const std::string op = p + "orientation.";
    Quat& q = out->orientation;
    if (!number(*ori, "x", op, -1.01, 1.01, &q.x) || !number(*ori, "y", op, -1.01, 1.01, &q.y) ||
        !number(*ori, "z", op, -1.01, 1.01, &q.z) || !number(*ori, "w", op, -1.01, 1.01, &q.w))
      return false;
    const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    // Senders with float32 quaternions are off by ~1e-7; 1e-2 still catches a yaw sent as w.
    if (std::abs(n - 1.0) > 1e-2)
      return fail(p + "orientation", "not a unit quaternion (norm " + fmt(n) + ")");
    q = {q.x / n, q.y / n, q.z / n, q.w / n};
    const json* vel = nullptr;
    if (!object(b, "velocity", p, &vel, false)) return false;
    if (vel) {
      Twist t;
      const std::string vp = p + "velocity.";
      if (!number(*vel, "v", vp, -kMaxSpeed_mps, kMaxSpeed_mps, &t.v_mps) ||
          !number(*vel, "omega", vp, -kMaxYawRate_radps, kMaxYawRate_radps, &t.omega_radps))
        return false;
      out->velocity = t;
    }
    return true;
  }

  static std::string fmt(double d) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", d);
    return buf;
  }
};

bool parse_version(const std::string& s, int* major, int* minor) {
  // "MAJOR.MINOR", each 1-4 decimal digits.
  const auto dot = s.find('.');
  if (dot == std::string::npos || dot == 0 || dot > 4 || s.size() - dot - 1 == 0 ||
      s.size() - dot - 1 > 4)
    return false;
  int parts[2] = {0, 0};
  for (std::size_t i = 0, k = 0; i < s.size(); ++i) {
    if (i == dot) {
      k = 1;
      continue;
    }
    if (s[i] < '0' || s[i] > '9') return false;
    parts[k] = parts[k] * 10 + (s[i] - '0');
  }
  *major = parts[0];
  *minor = parts[1];
  return true;
}

/// The envelope (proto, ver, type, session, seq, stamp); the packet's type into *type.
bool read_envelope(Reader& rd, const json& doc, Envelope* e, std::string* type) {
  std::string proto, ver;
  if (!rd.string(doc, "proto", "", 32, &proto)) return false;
  if (proto != kProto) return rd.fail("proto", "not \"agv-udp\"");
  if (!rd.string(doc, "ver", "", 16, &ver)) return false;
  if (!parse_version(ver, &e->ver_major, &e->ver_minor))
    return rd.fail("ver", "must be \"MAJOR.MINOR\"");
  if (e->ver_major != kVersionMajor)
    return rd.fail("ver", "unsupported major version " + ver + " (this station speaks " +
                              std::to_string(kVersionMajor) + ".x)");
  if (!rd.string(doc, "type", "", 32, type)) return false;
  if (!rd.integer(doc, "session", "", 1, kMaxInteger, &e->session)) return false;
  if (!rd.integer(doc, "seq", "", 0, kMaxInteger, &e->seq)) return false;
  const json* stamp = nullptr;
  if (!rd.object(doc, "stamp", "", &stamp)) return false;
  std::uint64_t sec = 0, nsec = 0;
  if (!rd.integer(*stamp, "sec", "stamp.", 0, kMaxInteger, &sec)) return false;
  if (!rd.integer(*stamp, "nsec", "stamp.", 0, 999'999'999, &nsec)) return false;
  e->stamp = {static_cast<std::int64_t>(sec), static_cast<std::uint32_t>(nsec)};
  return true;
}

bool read_pose(Reader& rd, const json& doc, Payload* out) {
  PosePacket p;
  std::string origin = "self", frame = "enu";
  if (!rd.string(doc, "origin", "", 16, &origin, false)) return false;
  if (origin == "mocap")
    p.origin = Origin::mocap;
  else if (origin != "self")
    return rd.fail("origin", "must be \"self\" or \"mocap\"");
  if (!rd.string(doc, "frame", "", 16, &frame, false)) return false;
  if (frame != "enu") return rd.fail("frame", "must be \"enu\"");
  const json* bodies = rd.member(doc, "bodies");
  if (!bodies) return rd.fail("bodies", "missing");
  if (!bodies->is_array() || bodies->empty() || bodies->size() > kMaxBodies)
    return rd.fail("bodies", "must be an array of 1.." + std::to_string(kMaxBodies) + " bodies");
  std::set<std::string> names;
  for (std::size_t i = 0; i < bodies->size(); ++i) {
    BodyState b;
    if (!rd.body((*bodies)[i], "bodies[" + std::to_string(i) + "]", &b)) return false;
    if (!names.insert(b.name).second)
      return rd.fail("bodies[" + std::to_string(i) + "].name", "repeats \"" + b.name + "\"");
    p.bodies.push_back(std::move(b));
  }
  *out = std::move(p);
  return true;
}

bool read_heartbeat(Reader& rd, const json& doc, Payload* out) {
  HeartbeatPacket h;
  if (!rd.name(doc, "vehicle", "", &h.vehicle) ||
      !rd.string(doc, "status", "", kMaxStatus, &h.status, false, true))
    return false;
  *out = std::move(h);
  return true;
}

bool read_cmd_vel(Reader& rd, const json& doc, Payload* out) {
  CmdVelPacket c;
  if (!rd.name(doc, "vehicle", "", &c.vehicle) ||
      !rd.number(doc, "v", "", -kMaxSpeed_mps, kMaxSpeed_mps, &c.v_mps) ||
      !rd.number(doc, "omega", "", -kMaxYawRate_radps, kMaxYawRate_radps, &c.omega_radps) ||
      !rd.number(doc, "ttl", "", 0.0, kMaxTtl_s, &c.ttl_s))
    return false;
  if (c.ttl_s <= 0.0) return rd.fail("ttl", "must be > 0");
  *out = std::move(c);
  return true;
}

bool read_state(Reader& rd, const json& doc, Payload* out) {
  StatePacket s;
  if (!rd.name(doc, "vehicle", "", &s.vehicle)) return false;
  const json* b = rd.member(doc, "body");
  if (!b) return rd.fail("body", "missing");
  if (!rd.body(*b, "body", &s.body)) return false;
  *out = std::move(s);
  return true;
}

/// A mission's optional waypoints array.
bool read_waypoints(Reader& rd, const json& doc, MissionPacket* m) {
  if (const json* w = rd.member(doc, "waypoints")) {
    if (!w->is_array() || w->size() > kMaxWaypoints)
      return rd.fail("waypoints", "must be an array of at most " + std::to_string(kMaxWaypoints));
    for (std::size_t i = 0; i < w->size(); ++i) {
      Vec2 p;
      if (!rd.vec2((*w)[i], "waypoints[" + std::to_string(i) + "]", &p)) return false;
      m->waypoints.push_back(p);
    }
  }
  return true;
}

bool read_neighbours(Reader& rd, const json& doc, MissionPacket* m) {
  const json* n = rd.member(doc, "neighbours");
  if (!n) return true;
  if (!n->is_array() || n->size() > kMaxNeighbours)
    return rd.fail("neighbours", "must be an array of at most " + std::to_string(kMaxNeighbours));
  for (std::size_t i = 0; i < n->size(); ++i) {
    const json& e = (*n)[i];
    const std::string path = "neighbours[" + std::to_string(i) + "]";
    if (!e.is_string() || e.get_ref<const std::string&>().empty() ||
        e.get_ref<const std::string&>().size() > kMaxName)
      return rd.fail(path, "must be a name of 1.." + std::to_string(kMaxName) + " bytes");
    m->neighbours.push_back(e.get<std::string>());
  }
  return true;
}

bool read_mission(Reader& rd, const json& doc, Payload* out) {
  MissionPacket m;
  std::string role;
  if (!rd.name(doc, "vehicle", "", &m.vehicle) || !rd.string(doc, "role", "", 16, &role) ||
      !rd.name(doc, "leader", "", &m.leader))
    return false;
  if (role == "leader")
    m.role = Role::leader;
  else if (role == "follower")
    m.role = Role::follower;
  else
    return rd.fail("role", "must be \"leader\" or \"follower\"");
  if (!read_waypoints(rd, doc, &m)) return false;
  if (!rd.number(doc, "speed", "", 0.0, kMaxSpeed_mps, &m.speed_mps, false)) return false;
  if (m.role == Role::leader && (m.waypoints.empty() || !(m.speed_mps > 0.0)))
    return rd.fail("waypoints", "a leader's mission needs waypoints and a speed > 0");
  if (const json* s = rd.member(doc, "slot")) {
    Vec2 p;
    if (!rd.vec2(*s, "slot", &p)) return false;
    m.slot = p;
  }
  if (m.role == Role::follower && !m.slot)
    return rd.fail("slot", "missing (a follower needs its slot)");
  if (!read_neighbours(rd, doc, &m)) return false;
  *out = std::move(m);
  return true;
}

/// The payload of a packet of `type`.
bool read_payload(Reader& rd, const json& doc, const std::string& type, Payload* out) {
  if (type == "pose") return read_pose(rd, doc, out);
  if (type == "heartbeat") return read_heartbeat(rd, doc, out);
  if (type == "cmd_vel") return read_cmd_vel(rd, doc, out);
  if (type == "state") return read_state(rd, doc, out);
  if (type == "mission") return read_mission(rd, doc, out);
  return rd.fail("type", "unknown packet type \"" + type + "\"");
}

ParseResult parse_impl(std::string_view datagram) {
  ParseResult r;
  if (datagram.size() > kMaxDatagram) {
    r.error = "datagram of " + std::to_string(datagram.size()) + " bytes (max " +
              std::to_string(kMaxDatagram) + ")";
    return r;
  }
  if (json_nesting_exceeds(datagram, kMaxJsonDepth)) {
    r.error = "nested deeper than " + std::to_string(kMaxJsonDepth) + " levels";
    return r;
  }
  const json doc =
      json::parse(datagram.begin(), datagram.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) {
    r.error = "not valid JSON (or not UTF-8)";
    return r;
  }
  if (!doc.is_object()) {
    r.error = "packet must be a JSON object";
    return r;
  }
  Reader rd;
  Packet pk;
  std::string type;
  if (read_envelope(rd, doc, &pk.envelope, &type) && read_payload(rd, doc, type, &pk.payload))
    r.packet = std::move(pk);
  else
    r.error = rd.err;
  return r;
}

double q6(double x) { return std::round(x * 1e6) / 1e6; }
double q9(double x) { return std::round(x * 1e9) / 1e9; }

bool finite_in(double x, double lim) { return std::isfinite(x) && std::abs(x) <= lim; }

bool check_name(const std::string& n) { return !n.empty() && n.size() <= kMaxName; }

ojson body_json(const BodyState& b, std::string* why) {
  const auto& p = b.position;
  const auto& q = b.orientation;
  if (!check_name(b.name)) *why = "body name must be 1.." + std::to_string(kMaxName) + " bytes";
  if (!finite_in(p.x, kMaxPosition_m) || !finite_in(p.y, kMaxPosition_m) ||
      !finite_in(p.z, kMaxPosition_m))
    *why = "position of " + b.name + " out of range";
  const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
  if (!std::isfinite(n) || std::abs(n - 1.0) > 1e-6)
    *why = "orientation of " + b.name + " is not a unit quaternion";
  ojson j;
  j["name"] = b.name;
  j["position"] = {{"x", q6(p.x)}, {"y", q6(p.y)}, {"z", q6(p.z)}};
  j["orientation"] = {{"x", q9(q.x)}, {"y", q9(q.y)}, {"z", q9(q.z)}, {"w", q9(q.w)}};
  if (b.velocity) {
    if (!finite_in(b.velocity->v_mps, kMaxSpeed_mps) ||
        !finite_in(b.velocity->omega_radps, kMaxYawRate_radps))
      *why = "velocity of " + b.name + " out of range";
    j["velocity"] = {{"v", q6(b.velocity->v_mps)}, {"omega", q6(b.velocity->omega_radps)}};
  }
  return j;
}

std::string encode_impl(const Envelope& e, const Payload& payload, std::string* error) {
  std::string why;
  ojson j;
  j["proto"] = kProto;
  j["ver"] = std::to_string(e.ver_major) + "." + std::to_string(e.ver_minor);
  j["type"] = type_name(payload);
  if (e.session < 1 || e.session > kMaxInteger) why = "session out of range";
  if (e.seq > kMaxInteger) why = "seq out of range";
  if (e.stamp.sec < 0 || e.stamp.nsec > 999'999'999) why = "stamp out of range";
  j["session"] = e.session;
  j["seq"] = e.seq;
  j["stamp"] = {{"sec", e.stamp.sec}, {"nsec", e.stamp.nsec}};
  std::visit(
      [&](const auto& p) {
        using T = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<T, PosePacket>) {
          if (p.origin == Origin::mocap) j["origin"] = "mocap";
          if (p.bodies.empty()) why = "a pose packet needs at least one body";
          if (p.bodies.size() > kMaxBodies) why = "too many bodies";
          ojson arr = ojson::array();
          for (const auto& b : p.bodies) arr.push_back(body_json(b, &why));
          j["bodies"] = std::move(arr);
        } else if constexpr (std::is_same_v<T, HeartbeatPacket>) {
          if (!check_name(p.vehicle))
            why = "vehicle name must be 1.." + std::to_string(kMaxName) + " bytes";
          if (p.status.size() > kMaxStatus) why = "status too long";
          j["vehicle"] = p.vehicle;
          if (!p.status.empty()) j["status"] = p.status;
        } else if constexpr (std::is_same_v<T, CmdVelPacket>) {
          if (!check_name(p.vehicle))
            why = "vehicle name must be 1.." + std::to_string(kMaxName) + " bytes";
          if (!finite_in(p.v_mps, kMaxSpeed_mps) || !finite_in(p.omega_radps, kMaxYawRate_radps))
            why = "cmd_vel out of range";
          if (!(p.ttl_s > 0.0 && p.ttl_s <= kMaxTtl_s)) why = "ttl must be in (0, 10] s";
          j["vehicle"] = p.vehicle;
          j["v"] = q6(p.v_mps);
          j["omega"] = q6(p.omega_radps);
          j["ttl"] = q6(p.ttl_s);
        } else if constexpr (std::is_same_v<T, StatePacket>) {
          if (!check_name(p.vehicle))
            why = "vehicle name must be 1.." + std::to_string(kMaxName) + " bytes";
          j["vehicle"] = p.vehicle;
          j["body"] = body_json(p.body, &why);
        } else {
          if (!check_name(p.vehicle) || !check_name(p.leader))
            why = "vehicle and leader names must be 1..64 bytes";
          j["vehicle"] = p.vehicle;
          j["role"] = p.role == Role::leader ? "leader" : "follower";
          j["leader"] = p.leader;
          if (p.waypoints.size() > kMaxWaypoints) why = "too many waypoints";
          if (!p.waypoints.empty()) {
            ojson arr = ojson::array();
            for (const Vec2& w : p.waypoints) {
              if (!finite_in(w.x, kMaxPosition_m) || !finite_in(w.y, kMaxPosition_m))
                why = "waypoint out of range";
              arr.push_back({{"x", q6(w.x)}, {"y", q6(w.y)}});
            }
            j["waypoints"] = std::move(arr);
          }
          if (!(p.speed_mps >= 0.0 && p.speed_mps <= kMaxSpeed_mps)) why = "speed out of range";
          if (p.role == Role::leader) j["speed"] = q6(p.speed_mps);
          if (p.slot) {
            if (!finite_in(p.slot->x, kMaxPosition_m) || !finite_in(p.slot->y, kMaxPosition_m))
              why = "slot out of range";
            j["slot"] = {{"x", q6(p.slot->x)}, {"y", q6(p.slot->y)}};
          }
          if (p.neighbours.size() > kMaxNeighbours) why = "too many neighbours";
          for (const auto& n : p.neighbours)
            if (!check_name(n)) why = "neighbour names must be 1..64 bytes";
          j["neighbours"] = p.neighbours;
        }
      },
      payload);
  if (why.empty()) {
    std::string text = j.dump(-1, ' ', false, json::error_handler_t::strict);
    if (text.size() <= kMaxDatagram) return text;
    why = std::string(type_name(payload)) + " packet of " + std::to_string(text.size()) +
          " bytes exceeds " + std::to_string(kMaxDatagram);
  }
  if (error) *error = why;
  return {};
}

}  // namespace

double yaw_of(const Quat& q) {
  // Yaw of the z-y-x (yaw-pitch-roll) decomposition, ENU: CCW about the up axis.
  return wrap_angle(std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)));
}

Quat quat_of_yaw(double yaw_rad) {
  return {0.0, 0.0, std::sin(yaw_rad / 2.0), std::cos(yaw_rad / 2.0)};
}

BodyState BodyState::from_pose(std::string name, const Pose2& pose, std::optional<Twist> velocity) {
  BodyState b;
  b.name = std::move(name);
  b.position = {pose.x, pose.y, 0.0};
  b.orientation = quat_of_yaw(pose.theta);
  b.velocity = velocity;
  return b;
}

const char* type_name(const Payload& p) {
  switch (p.index()) {
    case 0:
      return "pose";
    case 1:
      return "heartbeat";
    case 2:
      return "cmd_vel";
    case 3:
      return "state";
    case 4:
      return "mission";
  }
  return "?";
}

ParseResult parse(std::string_view datagram) noexcept {
  try {
    return parse_impl(datagram);
  } catch (const std::exception& e) {  // bad_alloc, or a nlohmann type error we did not foresee
    ParseResult r;
    r.error = std::string("internal parser error: ") + e.what();
    return r;
  } catch (...) {
    ParseResult r;
    r.error = "internal parser error";
    return r;
  }
}

std::string encode(const Envelope& envelope, const Payload& payload, std::string* error) {
  try {
    return encode_impl(envelope, payload, error);
  } catch (const std::exception& e) {  // invalid UTF-8 in a name (strict dump), bad_alloc
    if (error) *error = std::string("cannot encode: ") + e.what();
    return {};
  }
}

Stamp stamp_now() {
  const std::int64_t ns = wall_ns();
  return {ns / 1'000'000'000, static_cast<std::uint32_t>(ns % 1'000'000'000)};
}

std::uint64_t new_session_id() {
  std::random_device rd;
  std::mt19937_64 gen(
      (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
      static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  std::uint64_t s = 0;
  while (s == 0) s = gen() & kMaxInteger;
  return s;
}

bool split_host_port(std::string_view text, std::string* host, unsigned short* port,
                     bool allow_zero) {
  std::string_view h, p;
  if (!text.empty() && text.front() == '[') {
    const auto close = text.find(']');
    if (close == std::string_view::npos || close + 1 >= text.size() || text[close + 1] != ':')
      return false;
    h = text.substr(1, close - 1);
    p = text.substr(close + 2);
  } else {
    const auto colon = text.rfind(':');
    if (colon == std::string_view::npos) return false;
    h = text.substr(0, colon);
    p = text.substr(colon + 1);
    if (h.find(':') != std::string_view::npos) return false;  // bare IPv6 needs brackets
  }
  if (h.empty() || p.empty() || p.size() > 5) return false;
  unsigned value = 0;
  for (char c : p) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + static_cast<unsigned>(c - '0');
  }
  if (value > 65535 || (value == 0 && !allow_zero)) return false;
  *host = std::string(h);
  *port = static_cast<unsigned short>(value);
  return true;
}

const char* to_string(SeqVerdict v) {
  switch (v) {
    case SeqVerdict::first:
      return "first";
    case SeqVerdict::ok:
      return "ok";
    case SeqVerdict::lost:
      return "lost";
    case SeqVerdict::duplicate:
      return "duplicate";
    case SeqVerdict::reordered:
      return "reordered";
    case SeqVerdict::restarted:
      return "restarted";
  }
  return "?";
}

SeqResult SequenceTracker::observe(std::uint64_t session, std::uint64_t seq) {
  if (!started_ || session != session_) {
    if (started_ && session == previous_session_) {  // a straggler from before the restart
      ++counters_.reordered;
      return {SeqVerdict::reordered, 0};
    }
    const bool restart = started_;
    if (restart) {
      previous_session_ = session_;
      ++counters_.restarts;
    }
    started_ = true;
    session_ = session;
    newest_ = seq;
    window_ = 1;
    ++counters_.accepted;
    return {restart ? SeqVerdict::restarted : SeqVerdict::first, 0};
  }
  if (seq > newest_) {
    const std::uint64_t d = seq - newest_;
    window_ = d >= kWindow ? 0 : window_ << d;
    window_ |= 1;
    newest_ = seq;
    ++counters_.accepted;
    if (d == 1) return {SeqVerdict::ok, 0};
    counters_.lost += d - 1;
    return {SeqVerdict::lost, d - 1};
  }
  const std::uint64_t back = newest_ - seq;
  if (back < kWindow) {
    const std::uint64_t bit = std::uint64_t{1} << back;
    if (window_ & bit) {
      ++counters_.duplicates;
      return {SeqVerdict::duplicate, 0};
    }
    window_ |= bit;
    if (counters_.lost > 0) --counters_.lost;  // it was counted lost when the gap was seen
  }
  ++counters_.reordered;  // older than the window: cannot tell late from duplicate; drop either way
  return {SeqVerdict::reordered, 0};
}

}  // namespace agv::json_udp
