// `agv-station vehicle --protocol mavlink`: one emulated rover speaking MAVLink 2 to the station,
// with an ArduPilot-like (GUIDED) or PX4-like (OFFBOARD) command interface and the simulator's
// kinematics (control/kinematics). This file owns the protocol side (RoverEmulator: the socket,
// one handler per message, the periodic frames and the report); the rover itself is
// rover_model.hpp. What it accepts, refuses and sends: docs/mavlink.md, "Rover emulator".
// Plain POSIX UDP: one socket, poll() with the stream period.
#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "control/kinematics.hpp"
#include "server/core/clock.hpp"
#include "server/emulator/rover_model.hpp"
#include "server/emulator/vehicle_command.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/source_conversions.hpp"

namespace agv {

namespace emulator {

namespace {

namespace ml = mavlink;

constexpr std::uint8_t kTypeGroundRover = 10;
constexpr std::uint8_t kTypeGcs = 6;
constexpr std::uint8_t kAutopilotArdupilot = 3;
constexpr std::uint8_t kAutopilotPx4 = 12;
constexpr std::uint8_t kFlagCustom = 1, kFlagGuided = 8, kFlagArmed = 128;
constexpr std::uint8_t kStateStandby = 3, kStateActive = 4;  // MAV_STATE
constexpr std::uint16_t kCmdDoSetMode = 176, kCmdArmDisarm = 400, kCmdRequestMessage = 512;
constexpr std::uint8_t kAccepted = 0, kTemporarilyRejected = 1, kDenied = 2, kUnsupported = 3,
                       kFailed = 4;
constexpr std::uint32_t kPx4MainOffboard = 6, kPx4MainAuto = 4,
                        kPx4SubMission = 4;  // DO_SET_MODE p2, p3
constexpr double kHeartbeatPeriod_s = 1.0;
// Mission upload (vehicle side): bounded, with the vehicle's retries.
constexpr std::size_t kMaxMissionItems = 1000;    // more: MAV_MISSION_NO_SPACE
constexpr double kMissionRequestTimeout_s = 0.5;  // re-request an item not received after this
constexpr int kMissionRequestRetries = 5;         // then the transfer is cancelled

/// --system-id, else the digits ending the id (agv7 → 7; none or more than 3: 0, invalid).
int system_id_of(const VehicleOptions& o) {
  if (o.system_id != 0) return o.system_id;
  const std::string& id = o.ids.front();
  std::size_t i = id.size();
  while (i > 0 && std::isdigit(static_cast<unsigned char>(id[i - 1]))) --i;
  if (i == id.size() || id.size() - i > 3) return 0;
  return std::stoi(id.substr(i));
}

/// The rover at start: in Hold, disarmed, at the first --pose, with the --origin (if any).
Rover initial_rover(const VehicleOptions& options, std::uint8_t sysid) {
  Rover r;
  r.px4 = options.autopilot == Autopilot::px4;
  r.sysid = sysid;
  r.drive = options.drive;
  if (!options.poses.empty()) r.pose = options.poses.front();
  r.mode = r.px4 ? kPx4Hold : kRoverHold;
  if (options.origin)
    r.origin = ml::GeoOrigin{static_cast<std::int32_t>(std::lround(options.origin->lat_deg * 1e7)),
                             static_cast<std::int32_t>(std::lround(options.origin->lon_deg * 1e7)),
                             static_cast<std::int32_t>(std::lround(options.origin->alt_m * 1e3))};
  r.record(0.0);
  return r;
}

/// Why a mission item is refused (a MAV_MISSION_RESULT), or ACCEPTED. As ArduPilot Rover and PX4:
/// NAV_WAYPOINT in a global frame only (LOCAL_NED is refused), DO_CHANGE_SPEED, nothing else; a
/// fence (mission_type 1) takes the exclusion polygon vertices and circles in a global frame.
std::uint8_t item_refusal(const ml::MissionItemInt& it) {
  namespace result = ml::mission_result;
  if (it.mission_type == ml::mission_type::kFence) {
    if (it.command != ml::cmd::kNavFencePolygonVertexExclusion &&
        it.command != ml::cmd::kNavFenceCircleExclusion)
      return result::kUnsupported;
    return ml::is_global_frame(it.frame) ? result::kAccepted : result::kUnsupportedFrame;
  }
  if (it.command == ml::cmd::kNavWaypoint)
    return ml::is_global_frame(it.frame) ? result::kAccepted : result::kUnsupportedFrame;
  return it.command == ml::cmd::kDoChangeSpeed ? result::kAccepted : result::kUnsupported;
}

nlohmann::json origin_json(const std::optional<ml::GeoOrigin>& o) {
  if (!o) return nullptr;
  return {{"lat_e7", o->lat_e7}, {"lon_e7", o->lon_e7}, {"alt_mm", o->alt_mm}};
}

/// The vehicle side of a mission upload in progress: items requested one by one from the station.
struct MissionTransfer {
  bool active = false;
  std::uint16_t count = 0;
  std::uint16_t next = 0;  // seq requested
  std::vector<ml::MissionItemInt> items;
  int requests = 0;  // sends of the current request
  double next_request_s = 0;
  std::uint8_t gcs_sys = 0, gcs_comp = 0;
};

/// One emulated rover on one UDP socket connected to the station: the MAVLink side of a Rover.
/// Each loop turn waits for datagrams until the next periodic frame is due (or the next mission
/// item request), hands every frame received to its handler (on_*), then steps the rover and
/// sends what is due.
class RoverEmulator {
 public:
  RoverEmulator(const VehicleOptions& options, std::uint8_t sysid)
      : options_(options),
        gcs_(options.gcs.empty() ? "127.0.0.1:14550" : options.gcs),
        rover_(initial_rover(options, sysid)),
        period_s_(1.0 / options.rate_hz) {}
  ~RoverEmulator() { close_socket(); }
  RoverEmulator(const RoverEmulator&) = delete;
  RoverEmulator& operator=(const RoverEmulator&) = delete;

  /// Resolves --gcs and connect()s a UDP socket to it; false, the reason on stderr, if it cannot.
  bool open_socket();
  /// Runs until --duration elapses or SIGINT/SIGTERM, then closes the socket.
  void run();
  /// The --report document.
  nlohmann::json report() const;

 private:
  double now_s() const { return seconds_since(t0_); }
  void close_socket();
  double wait_s(double t) const;
  bool addressed_to_us(std::uint8_t target_system) const {
    return target_system == 0 || target_system == rover_.sysid;
  }

  // Out: every send is one datagram, frames from sysid/compid N/1.
  void send(std::initializer_list<ml::Message> msgs);
  void ack(std::uint16_t cmd, std::uint8_t result, const ml::FrameHeader& to);
  void mission_ack(std::uint8_t type, std::uint8_t result);
  void request_item(std::uint8_t type, double t);
  void send_origin();
  void send_heartbeat();
  void send_pose(double t);

  // In: one handler per message kind.
  void receive(double wait_s);
  void on_frame(const ml::Frame& f, double t);
  void on_heartbeat(const ml::Heartbeat& hb);
  void on_setpoint(const ml::SetPositionTargetLocalNed& sp, double t);
  void on_command_long(const ml::CommandLong& c, const ml::FrameHeader& from, double t);
  void on_set_mode(const ml::CommandLong& c, const ml::FrameHeader& from, double t);
  std::uint8_t set_px4_mode(const ml::CommandLong& c, double t);
  std::uint8_t set_ardupilot_mode(const ml::CommandLong& c);
  void on_request_message(const ml::CommandLong& c, const ml::FrameHeader& from);
  void on_arm(const ml::CommandLong& c, const ml::FrameHeader& from, double t);
  void on_set_origin(const ml::SetGpsGlobalOrigin& so);
  void on_relayed_state(const ml::FrameHeader& from);
  void on_mission_count(const ml::MissionCount& mc, const ml::FrameHeader& from, double t);
  void on_mission_item(const ml::MissionItemInt& it, double t);
  void accept_mission(std::uint8_t type);

  // Each loop turn, after the datagrams.
  void step(double t);
  void retry_mission_request(double t);
  void drive(double t);

  const VehicleOptions& options_;
  const std::string gcs_;  // HOST:PORT
  Rover rover_;
  std::array<MissionTransfer, 2> transfers_;  // by mission_type: 0 mission, 1 fence
  const double period_s_;                     // of the pose stream
  int fd_ = -1;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
  std::uint8_t seq_ = 0;  // of our frames
  std::uint64_t send_errors_ = 0;
  ml::Parser parser_;
  std::array<std::uint8_t, 2048> buf_{};
  double next_pose_s_ = 0.0, next_hb_s_ = 0.0, last_step_s_ = 0.0;
  std::uint64_t malformed_ = 0;  // datagrams without one valid frame
};

// ---- Socket and loop ------------------------------------------------------------------------

bool RoverEmulator::open_socket() {
  const auto colon = gcs_.rfind(':');
  if (colon == std::string::npos) {
    std::cerr << "agv-station vehicle: --gcs must be HOST:PORT\n";
    return false;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  if (::getaddrinfo(gcs_.substr(0, colon).c_str(), gcs_.substr(colon + 1).c_str(), &hints, &res) !=
          0 ||
      !res) {
    std::cerr << "agv-station vehicle: cannot resolve --gcs " << gcs_ << "\n";
    return false;
  }
  fd_ = ::socket(res->ai_family, SOCK_DGRAM, 0);
  // connect(): the station's replies come from the port we send to, and only from there.
  const bool connected = fd_ >= 0 && ::connect(fd_, res->ai_addr, res->ai_addrlen) == 0;
  ::freeaddrinfo(res);
  if (!connected) {
    std::cerr << "agv-station vehicle: cannot open a UDP socket to " << gcs_ << "\n";
    close_socket();
    return false;
  }
  return true;
}

void RoverEmulator::close_socket() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void RoverEmulator::run() {
  const StopSignals signals;  // SIGINT / SIGTERM end the loop below
  t0_ = std::chrono::steady_clock::now();
  send_origin();  // once at start, as ArduPilot does when its EKF origin is set (may be lost: on
                  // request)
  while (!StopSignals::requested()) {
    const double t = now_s();
    if (options_.duration_s > 0 && t >= options_.duration_s) break;
    receive(wait_s(t));
    step(now_s());
  }
  close_socket();
}

/// Until the next periodic frame, or the next re-request of a mission item.
double RoverEmulator::wait_s(double t) const {
  double wait = std::min(next_pose_s_, next_hb_s_) - t;
  for (const MissionTransfer& tr : transfers_)
    if (tr.active) wait = std::min(wait, tr.next_request_s - t);
  return wait;
}

// ---- Out ------------------------------------------------------------------------------------

void RoverEmulator::send(std::initializer_list<ml::Message> msgs) {
  std::vector<std::uint8_t> dg;
  for (const auto& m : msgs) {
    auto f = ml::encode(m, rover_.sysid, 1, seq_++);
    dg.insert(dg.end(), f.begin(), f.end());
  }
  if (::send(fd_, dg.data(), dg.size(), 0) < 0)
    ++send_errors_;  // e.g. ECONNREFUSED: station not up yet
}

void RoverEmulator::ack(std::uint16_t cmd, std::uint8_t result, const ml::FrameHeader& to) {
  ml::CommandAck a;
  a.command = cmd;
  a.result = result;
  a.target_system = to.sysid;
  a.target_component = to.compid;
  send({a});
}

/// MISSION_ACK to the station of the current transfer; a refusal is counted by its name.
void RoverEmulator::mission_ack(std::uint8_t type, std::uint8_t result) {
  ml::MissionAck a;
  a.target_system = transfers_[type].gcs_sys;
  a.target_component = transfers_[type].gcs_comp;
  a.type = result;
  a.mission_type = type;
  if (result != ml::mission_result::kAccepted)
    ++rover_.mission_nacks[ml::mission_result_name(result)];
  send({a});
}

/// (Re)requests the item the transfer waits for, and arms its timeout.
void RoverEmulator::request_item(std::uint8_t type, double t) {
  auto& tr = transfers_[type];
  ml::MissionRequestInt q;
  q.seq = tr.next;
  q.mission_type = type;
  q.target_system = tr.gcs_sys;
  q.target_component = tr.gcs_comp;
  ++tr.requests;
  ++rover_.mission_requests;
  tr.next_request_s = t + kMissionRequestTimeout_s;
  send({q});
}

/// GPS_GLOBAL_ORIGIN, if we have one.
void RoverEmulator::send_origin() {
  if (!rover_.origin) return;
  send({ml::GpsGlobalOrigin{rover_.origin->lat_e7, rover_.origin->lon_e7, rover_.origin->alt_mm,
                            0}});
}

void RoverEmulator::send_heartbeat() {
  ml::Heartbeat hb;
  hb.custom_mode = rover_.mode;
  hb.type = kTypeGroundRover;
  hb.autopilot = rover_.px4 ? kAutopilotPx4 : kAutopilotArdupilot;
  hb.base_mode =
      static_cast<std::uint8_t>(kFlagCustom | (rover_.armed ? kFlagArmed : 0) |
                                (rover_.mode == kRoverGuided && !rover_.px4 ? kFlagGuided : 0));
  hb.system_status = rover_.armed ? kStateActive : kStateStandby;
  send({hb});
}

/// ATTITUDE + LOCAL_POSITION_NED (NED, as the wire wants) of the pose and the twist applied: the
/// same messages the station's relay sends for a vehicle (relay_state).
void RoverEmulator::send_pose(double t) {
  ExternalPose state;
  state.pose = rover_.pose;
  state.velocity = rover_.applied;
  state.has_velocity = true;
  const auto [lp, att] = relay_state(state, static_cast<std::uint32_t>(t * 1000.0));
  send({att, lp});  // ATTITUDE first: the station pairs a position with the latest attitude
}

// ---- In -------------------------------------------------------------------------------------

/// Waits up to wait_s for a datagram, then handles every datagram queued.
void RoverEmulator::receive(double wait_s) {
  pollfd pfd{fd_, POLLIN, 0};
  if (wait_s <= 0 || ::poll(&pfd, 1, static_cast<int>(std::ceil(wait_s * 1000.0))) <= 0) return;
  while (true) {
    const ssize_t n = ::recv(fd_, buf_.data(), buf_.size(), MSG_DONTWAIT);
    if (n <= 0) break;
    const double t = now_s();
    const auto before = parser_.stats().frames_ok;
    parser_.parse_datagram(std::span<const std::uint8_t>(buf_.data(), static_cast<std::size_t>(n)),
                           [&](const ml::Frame& f) { on_frame(f, t); });
    if (parser_.stats().frames_ok == before) ++malformed_;
  }
}

void RoverEmulator::on_frame(const ml::Frame& f, double t) {
  const ml::Message& m = f.message;
  if (const auto* hb = std::get_if<ml::Heartbeat>(&m)) {
    on_heartbeat(*hb);
  } else if (const auto* sp = std::get_if<ml::SetPositionTargetLocalNed>(&m)) {
    on_setpoint(*sp, t);
  } else if (const auto* c = std::get_if<ml::CommandLong>(&m)) {
    on_command_long(*c, f.header, t);
  } else if (const auto* so = std::get_if<ml::SetGpsGlobalOrigin>(&m)) {
    on_set_origin(*so);
  } else if (std::holds_alternative<ml::LocalPositionNed>(m)) {
    on_relayed_state(f.header);
  } else if (const auto* mc = std::get_if<ml::MissionCount>(&m)) {
    on_mission_count(*mc, f.header, t);
  } else if (const auto* it = std::get_if<ml::MissionItemInt>(&m)) {
    on_mission_item(*it, t);
  }
}

void RoverEmulator::on_heartbeat(const ml::Heartbeat& hb) {
  if (hb.type == kTypeGcs) ++rover_.gcs_heartbeats;
}

/// The target twist; its time also tells whether the stream is unbroken (PX4's proof of life).
void RoverEmulator::on_setpoint(const ml::SetPositionTargetLocalNed& sp, double t) {
  if (!addressed_to_us(sp.target_system)) return;
  ++rover_.setpoints;
  if (t - rover_.last_sp_s > kPx4StreamGap_s) rover_.stream_start_s = t;
  rover_.last_sp_s = t;
  rover_.target = rover_.interpret(sp);
}

/// Counted by MAV_CMD; every command is answered with a COMMAND_ACK to its sender.
void RoverEmulator::on_command_long(const ml::CommandLong& c, const ml::FrameHeader& from,
                                    double t) {
  if (!addressed_to_us(c.target_system)) return;
  ++rover_.command_longs[std::to_string(c.command)];
  switch (c.command) {
    case kCmdDoSetMode:
      on_set_mode(c, from, t);
      break;
    case kCmdRequestMessage:
      on_request_message(c, from);
      break;
    case kCmdArmDisarm:
      on_arm(c, from, t);
      break;
    default:
      ack(c.command, kUnsupported, from);
      break;
  }
}

/// MAV_CMD_DO_SET_MODE: p1 must have the custom-mode flag; p2 (and for PX4 p3) is the mode.
void RoverEmulator::on_set_mode(const ml::CommandLong& c, const ml::FrameHeader& from, double t) {
  std::uint8_t result = kDenied;
  if (static_cast<int>(c.param[0]) & kFlagCustom)
    result = rover_.px4 ? set_px4_mode(c, t) : set_ardupilot_mode(c);
  if (result == kAccepted) rover_.record(t);
  if (result == kAccepted && !rover_.in_auto()) rover_.target = {};  // no pursuit twist left over
  ack(c.command, result, from);
}

/// PX4: OFFBOARD (main mode 6), AUTO.MISSION (4 / 4), any other AUTO sub mode → Hold.
std::uint8_t RoverEmulator::set_px4_mode(const ml::CommandLong& c, double t) {
  const auto main_mode = static_cast<std::uint32_t>(c.param[1]);
  if (main_mode == kPx4MainOffboard) {
    // OFFBOARD only while setpoints stream, and after more than 1 s of them.
    const bool live = t - rover_.last_sp_s < kPx4StreamGap_s &&
                      t - rover_.stream_start_s > kPx4StreamBeforeOffboard_s;
    if (!live) return kTemporarilyRejected;
    rover_.mode = kPx4Offboard;
    return kAccepted;
  }
  if (main_mode != kPx4MainAuto) return kDenied;
  if (static_cast<std::uint32_t>(c.param[2]) != kPx4SubMission) {
    rover_.mode = kPx4Hold;
    return kAccepted;
  }
  // AUTO.MISSION: refused without a mission (as PX4's mission checks would).
  if (rover_.mission.empty()) return kDenied;
  rover_.mode = kPx4Mission;
  rover_.start_route();
  return kAccepted;
}

/// ArduPilot Rover: GUIDED, HOLD, MANUAL (0), and AUTO if it holds a mission.
std::uint8_t RoverEmulator::set_ardupilot_mode(const ml::CommandLong& c) {
  const auto mode = static_cast<std::uint32_t>(c.param[1]);
  if (mode == kRoverAuto) {
    if (rover_.mission.empty()) return kDenied;  // Rover: no AUTO without a mission
    rover_.mode = kRoverAuto;
    rover_.start_route();
    return kAccepted;
  }
  if (mode != kRoverGuided && mode != kRoverHold && mode != 0) return kDenied;
  rover_.mode = mode;
  return kAccepted;
}

/// MAV_CMD_REQUEST_MESSAGE: only GPS_GLOBAL_ORIGIN is served; without an origin, FAILED and
/// nothing to send.
void RoverEmulator::on_request_message(const ml::CommandLong& c, const ml::FrameHeader& from) {
  if (static_cast<std::uint32_t>(c.param[0]) != ml::msgid::kGpsGlobalOrigin) {
    ack(c.command, kUnsupported, from);
    return;
  }
  ++rover_.origin_requests;
  ack(c.command, rover_.origin ? kAccepted : kFailed, from);
  send_origin();
}

/// MAV_CMD_COMPONENT_ARM_DISARM: p1 > 0.5 arms, else disarms; always accepted.
void RoverEmulator::on_arm(const ml::CommandLong& c, const ml::FrameHeader& from, double t) {
  rover_.armed = c.param[0] > 0.5F;
  rover_.record(t);
  ack(c.command, kAccepted, from);
}

void RoverEmulator::on_set_origin(const ml::SetGpsGlobalOrigin& so) {
  if (!addressed_to_us(so.target_system)) return;
  // ArduPilot's EKF takes an origin only while it has none; the vehicle answers with the
  // origin in use either way (common.xml: GPS_GLOBAL_ORIGIN "irrespective of whether the
  // origin is changed").
  const ml::GeoOrigin o{so.latitude, so.longitude, so.altitude};
  if (!rover_.origin && ml::valid_origin(o)) {
    rover_.origin = o;
    ++rover_.origin_sets_taken;
  } else {
    ++rover_.origin_sets_ignored;
  }
  send_origin();
}

/// Relay: another vehicle's LOCAL_POSITION_NED, counted by its sysid.
void RoverEmulator::on_relayed_state(const ml::FrameHeader& from) {
  if (from.sysid != rover_.sysid) ++rover_.states[std::to_string(from.sysid)];
}

/// MISSION_COUNT (mission_type 0 mission or 1 fence, to our sysid) starts an upload of that type
/// from its sender; a new one restarts it. Too many items: NO_SPACE; none: it is cleared.
void RoverEmulator::on_mission_count(const ml::MissionCount& mc, const ml::FrameHeader& from,
                                     double t) {
  const std::uint8_t type = mc.mission_type;
  if (mc.target_system != rover_.sysid || type >= transfers_.size()) return;
  auto& tr = transfers_[type];
  tr = {};
  tr.gcs_sys = from.sysid;
  tr.gcs_comp = from.compid;
  if (mc.count > kMaxMissionItems) {
    mission_ack(type, ml::mission_result::kNoSpace);
  } else if (mc.count == 0) {
    accept_mission(type);
  } else {
    tr.active = true;
    tr.count = mc.count;
    request_item(type, t);
  }
}

/// MISSION_ITEM_INT of the transfer: the item requested is taken and the next one requested.
void RoverEmulator::on_mission_item(const ml::MissionItemInt& it, double t) {
  const std::uint8_t type = it.mission_type;
  if (it.target_system != rover_.sysid || type >= transfers_.size()) return;
  auto& tr = transfers_[type];
  if (!tr.active) return;
  if (it.seq != tr.next) {
    // Out of order (a late duplicate or a skipped item): said so; the transfer goes on and
    // the item wanted is requested again on its timeout (ArduPilot does the same).
    mission_ack(type, ml::mission_result::kInvalidSequence);
    return;
  }
  if (const std::uint8_t refusal = item_refusal(it); refusal != ml::mission_result::kAccepted) {
    tr.active = false;  // a refused item ends the transfer
    mission_ack(type, refusal);
    return;
  }
  tr.items.push_back(it);
  ++tr.next;
  if (tr.next == tr.count) {
    accept_mission(type);
  } else {
    tr.requests = 0;
    request_item(type, t);
  }
}

/// The last item came: the upload replaces the mission (started at once when in AUTO) or the
/// fence (kept and reported; the emulator does not enforce it).
void RoverEmulator::accept_mission(std::uint8_t type) {
  auto& tr = transfers_[type];
  tr.active = false;
  if (type == ml::mission_type::kFence) {
    rover_.fence = std::move(tr.items);
    ++rover_.fences_received;
  } else {
    rover_.mission = std::move(tr.items);
    ++rover_.missions_received;
    if (rover_.in_auto()) rover_.start_route();
  }
  mission_ack(type, ml::mission_result::kAccepted);
}

// ---- Each loop turn -------------------------------------------------------------------------

void RoverEmulator::step(double t) {
  // PX4 leaves OFFBOARD when the stream stops (COM_OF_LOSS_T failsafe → Hold).
  if (rover_.px4 && rover_.mode == kPx4Offboard && t - rover_.last_sp_s >= kPx4LossTimeout_s) {
    rover_.mode = kPx4Hold;
    rover_.record(t);
  }
  retry_mission_request(t);
  drive(t);
  if (t >= next_hb_s_) {
    next_hb_s_ = t + kHeartbeatPeriod_s;
    send_heartbeat();
  }
  if (t >= next_pose_s_) {
    next_pose_s_ += period_s_;
    if (next_pose_s_ < t)
      next_pose_s_ = t + period_s_;  // fell behind (loaded machine): do not burst
    send_pose(t);
  }
}

/// An item not received in time is requested again; after the retries the transfer is cancelled.
void RoverEmulator::retry_mission_request(double t) {
  for (std::size_t i = 0; i < transfers_.size(); ++i) {
    const auto type = static_cast<std::uint8_t>(i);
    auto& tr = transfers_[i];
    if (!tr.active || t < tr.next_request_s) continue;
    if (tr.requests > kMissionRequestRetries) {  // the station is gone: give up
      tr.active = false;
      mission_ack(type, ml::mission_result::kOperationCancelled);
    } else {
      request_item(type, t);
    }
  }
}

/// AUTO: the pursuit sets the target (MISSION_ITEM_REACHED per waypoint reached). Then the
/// target, saturated, is integrated since the last turn if the autopilot would move.
void RoverEmulator::drive(double t) {
  if (rover_.in_auto() && rover_.armed && !rover_.mission_complete) {
    std::vector<std::uint16_t> just_reached;
    rover_.target = rover_.pursue(just_reached);
    for (const auto seq : just_reached) {
      ml::MissionItemReached m;
      m.seq = seq;
      send({m});
    }
  }
  rover_.applied = rover_.moving_allowed(t) ? saturate(rover_.target, rover_.drive) : Twist{};
  rover_.pose = integrate(rover_.pose, rover_.applied, t - last_step_s_);  // unicycle, exact arc
  last_step_s_ = t;
}

// ---- Report ---------------------------------------------------------------------------------

nlohmann::json RoverEmulator::report() const {
  const Rover& r = rover_;
  const nlohmann::json v = {
      {"id", options_.ids.front()},
      {"system_id", static_cast<int>(r.sysid)},
      {"autopilot", to_string(options_.autopilot)},
      {"final_pose", {{"x", r.pose.x}, {"y", r.pose.y}, {"theta", r.pose.theta}}},
      {"commands_received", r.setpoints},
      {"command_long_received", r.command_longs},
      {"gcs_heartbeats", r.gcs_heartbeats},
      {"states_received", r.states},
      {"mode_history", r.history},
      {"missions_received", r.missions_received},
      {"mission_requests_sent", r.mission_requests},
      {"mission_nacks_sent", r.mission_nacks},
      {"mission", mission_report(r)},
      {"fences_received", r.fences_received},
      {"fence", fence_report(r)},
      {"origin", origin_json(r.origin)},
      {"origin_sets_taken", r.origin_sets_taken},
      {"origin_sets_ignored", r.origin_sets_ignored},
      {"origin_requests", r.origin_requests},
      {"final_mode", mode_name(r.px4, r.mode)},
      {"armed", r.armed},
      {"malformed", malformed_},
      {"send_errors", send_errors_}};
  return {{"protocol", "mavlink"},
          {"gcs", gcs_},
          {"duration_s", now_s()},
          {"vehicles", nlohmann::json::array({v})}};
}

}  // namespace
}  // namespace emulator

int run_mavlink_vehicle(const VehicleOptions& options) {
  const int sysid = emulator::system_id_of(options);
  if (sysid < 1 || sysid > 255) {
    std::cerr << "agv-station vehicle: MAVLink system id must be 1..255 (--system-id, or digits "
                 "ending --id)\n";
    return 2;
  }
  emulator::RoverEmulator rover(options, static_cast<std::uint8_t>(sysid));
  if (!rover.open_socket()) return 2;
  rover.run();
  if (options.report_path.empty()) return 0;
  return write_vehicle_report(options.report_path, rover.report());
}

}  // namespace agv
