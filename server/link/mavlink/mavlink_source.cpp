// MavlinkSource: the MAVLink side of the UDP edge. One socket, one io_context, one thread.
// Datagrams in → per-endpoint rate limit → per-endpoint streaming Parser → per-vehicle state (the
// Link of its system id) → Fleet (poses in ENU, endpoints, HEARTBEAT details, counters). Commands
// out (Commander) → frames sent at once with sendto(2) from the caller's thread (the I/O thread
// alone uses the Asio socket object). The command and mission protocols run in CommandSender and
// MissionUpload, message conversions in source_conversions.hpp; this file owns the socket, the
// per-vehicle state and what is sent when (engage, setpoints, relay, missions, stop). Behaviour:
// docs/mavlink.md.
#include <sys/socket.h>

#include <boost/asio.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include "server/core/clock.hpp"
#include "server/link/mavlink/command_sender.hpp"
#include "server/link/mavlink/fence_upload.hpp"
#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mavlink_source.hpp"
#include "server/link/mavlink/mission_upload.hpp"
#include "server/link/mavlink/source_conversions.hpp"

namespace agv {

namespace asio = boost::asio;
using asio::ip::udp;
namespace ml = mavlink;

namespace {

constexpr std::uint8_t kMavTypeGcs = 6;
constexpr std::uint8_t kAutopilotInvalid = 8;
constexpr std::uint16_t kCmdArmDisarm = 400;
constexpr std::uint16_t kCmdRequestMessage = 512;  // MAV_CMD_REQUEST_MESSAGE, param1 = message id
constexpr std::uint32_t kRoverGuided = 15;         // ArduPilot ROVER_MODE
constexpr std::uint32_t kRoverAuto = 10;
constexpr std::uint32_t kRoverHold = 4;
constexpr std::uint32_t kPx4MainOffboard = 6;  // PX4_CUSTOM_MAIN_MODE_OFFBOARD
constexpr std::uint32_t kPx4MainAuto = 4;      // PX4_CUSTOM_MAIN_MODE_AUTO
constexpr std::uint32_t kPx4SubMission = 4;    // PX4_CUSTOM_SUB_MODE_AUTO_MISSION
constexpr std::uint32_t kPx4SubLoiter = 3;     // PX4_CUSTOM_SUB_MODE_AUTO_LOITER (rover "Hold")
constexpr std::size_t kMaxEndpoints = 1024;  // parsers / buckets kept; more share one overflow slot

}  // namespace

struct MavlinkSource::Impl : Commander {
  struct Step {
    ml::CommandLong cmd;
    std::string name;  // "DO_SET_MODE(GUIDED)"
  };
  struct Link {  // one registered vehicle, keyed by system id
    Link(std::uint8_t system_id, const MavlinkSourceOptions& o)
        : sysid(system_id),
          engage_command(command_options(o)),
          upload(upload_options(o)),
          origin_wait(command_options(o)),
          mode_req(command_options(o)),
          fence(upload_options(o), command_options(o)) {}
    std::uint8_t sysid;
    std::string vehicle_id;
    udp::endpoint ep;
    std::uint8_t compid = 1;
    std::optional<ml::Heartbeat> heartbeat;
    std::optional<ml::Attitude> attitude;
    std::string error;  // last engagement problem, kept in the detail
    std::string
        mission;  // relay: mission upload state ("mission uploaded (5 items)"), kept in the detail
    // engagement: its steps in order, the current one in flight in engage_command
    std::vector<Step> engage_steps;
    std::size_t engage_step = 0;
    CommandSender engage_command;
    double prestream_until_s = 0;  // PX4: the first step waits for this much streaming
    bool engaged = false;
    // setpoints
    std::optional<VelocityCommand> last_cmd;
    double last_cmd_s = 0;
    bool stop_sent = true;
    double next_stream_s = 0;
    // relay leader: mission upload (GCS side of the MAVLink mission protocol, upload direction)
    MissionUpload upload;
    std::string origin_note;  // said in the mission state when the origin is not the configured one
    // The vehicle's EKF origin (its GPS_GLOBAL_ORIGIN): global mission items are placed from it.
    std::optional<ml::GeoOrigin> origin;
    // A mission waiting for the EKF origin: MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN), preceded by
    // SET_GPS_GLOBAL_ORIGIN when the scenario configures one, retried like a command. It ends when
    // the GPS_GLOBAL_ORIGIN arrives, not on the request's COMMAND_ACK.
    struct OriginWait {
      explicit OriginWait(CommandSenderOptions o) : request(o) {}
      CommandSender request;
      std::vector<ml::Vec3> waypoints;
      double speed_mps = 0;
      std::optional<ml::Vec3> home;
      std::optional<ml::GeoOrigin> configured;
      std::string
          refused;  // a COMMAND_ACK of the request that was not ACCEPTED, for the failure text
    } origin_wait;
    // a mode change outside the engagement (AUTO after an upload, HOLD on stop); sent only while
    // no engagement is in flight
    struct ModeRequest {
      explicit ModeRequest(CommandSenderOptions o) : command(o) {}
      CommandSender command;
      std::string name;  // "DO_SET_MODE(AUTO)"
      bool to_auto = false;
    } mode_req;
    bool in_auto = false;        // our DO_SET_MODE(AUTO) was accepted: a stop must ask for HOLD
    bool mission_ready = false;  // the last upload was accepted (resume: AUTO again)
    std::optional<MissionSpec>
        last_mission;   // what send_mission was last given (resume: upload again)
    FenceUpload fence;  // the keep-out zones as the vehicle's fence (any run, fence_upload.hpp)
    bool px4() const { return heartbeat && is_px4(*heartbeat); }
    bool engaging() const { return engage_command.active(); }
    MavlinkTarget target() const { return {sysid, compid}; }
  };
  struct PerEndpoint {
    TokenBucket bucket;
    ml::Parser parser;
  };

  static CommandSenderOptions command_options(const MavlinkSourceOptions& o) {
    return {o.command_timeout_s, o.command_retries};
  }
  static MissionUploadOptions upload_options(const MavlinkSourceOptions& o) {
    return {o.mission_timeout_s, o.mission_retries, static_cast<std::uint8_t>(o.gcs_system_id)};
  }

  Impl(const MavlinkSourceOptions& o, Fleet& f)
      : options(o), fleet(f), socket(io), timer(io), t0(std::chrono::steady_clock::now()) {
    parser_config.accept_v1 = o.accept_v1;
    parser_config.accept_unsigned = o.accept_unsigned;
    if (o.signing_key.size() == 32) {
      ml::SigningKey k{};
      std::copy(o.signing_key.begin(), o.signing_key.end(), k.begin());
      parser_config.signing_key = k;
    }
    overflow.parser = ml::Parser(parser_config);
  }

  // ---- helpers (time, sending) ----
  double now_s() const { return seconds_since(t0); }
  std::uint32_t boot_ms() const { return static_cast<std::uint32_t>(now_s() * 1000.0); }
  std::uint8_t gcs_sys() const { return static_cast<std::uint8_t>(options.gcs_system_id); }
  std::uint8_t gcs_comp() const { return static_cast<std::uint8_t>(options.gcs_component_id); }

  /// Encodes `msgs` into one datagram (our system id unless `sysid` given) and sends it at once
  /// from the calling thread with sendto(2) on the socket's descriptor (the kernel serialises it
  /// with the I/O thread's receives; Asio's socket object is only used by the I/O thread). No post
  /// to the I/O thread: that would be one more thread wake-up on the pose → command path. UDP: a
  /// full send buffer is a lost datagram. Lock held (seq_).
  void send(const udp::endpoint& to, std::initializer_list<ml::Message> msgs, int sysid = -1,
            std::uint8_t compid = 0) {
    auto bytes = std::make_shared<std::vector<std::uint8_t>>();
    for (const auto& m : msgs) {
      auto f = ml::encode(m, sysid < 0 ? gcs_sys() : static_cast<std::uint8_t>(sysid),
                          sysid < 0 ? gcs_comp() : compid, seq++);
      if (parser_config.signing_key)
        ml::sign_frame(f, *parser_config.signing_key, 0, next_sign_timestamp());
      bytes->insert(bytes->end(), f.begin(), f.end());
    }
    (void)::sendto(socket.native_handle(), bytes->data(), bytes->size(), MSG_DONTWAIT, to.data(),
                   static_cast<socklen_t>(to.size()));
  }

  /// A command's frame to the link's vehicle, alone in its datagram (lock held).
  CommandSender::Send command_out(Link& l) {
    return [this, &l](const ml::CommandLong& c) { send(l.ep, {c}); };
  }
  /// A mission protocol frame to the link's vehicle (lock held).
  MissionUpload::Send mission_out(Link& l) {
    return [this, &l](const ml::Message& m) { send(l.ep, {m}); };
  }

  /// Signing timestamp: 10 µs units since 2015-01-01 00:00 UTC, strictly increasing per key.
  std::uint64_t next_sign_timestamp() {  // lock held
    constexpr std::int64_t k2015_unix_s = 1420070400;
    const std::int64_t now_us = wall_ns() / 1000;
    const auto ts = static_cast<std::uint64_t>(
        std::max<std::int64_t>(0, (now_us - k2015_unix_s * 1000000) / 10));
    last_sign_ts = std::max(ts, last_sign_ts + 1);
    return last_sign_ts;
  }

  Link* link_by_id(const std::string& id) {  // lock held
    auto it = sysid_of.find(id);
    if (it == sysid_of.end()) return nullptr;
    auto l = links.find(it->second);
    if (l == links.end()) return nullptr;
    // Still registered and still ours? Fleet::endpoint is "" for an id no longer registered.
    if (fleet.endpoint(id).empty()) return nullptr;
    return &l->second;
  }

  void refresh_detail(const Link& l) {  // lock held; Fleet never calls back under its lock
    std::string d = l.heartbeat ? heartbeat_detail(*l.heartbeat) : std::string("no HEARTBEAT yet");
    if (!l.error.empty()) d += "; " + l.error;
    if (!l.mission.empty()) d += "; " + l.mission;
    if (!l.fence.status().detail.empty()) d += "; " + l.fence.status().detail;
    fleet.set_detail(l.vehicle_id, std::move(d));
  }
  /// A change of the fence upload's state goes to the Fleet and the detail (lock held).
  void sync_fence(Link& l) {
    if (!l.fence.take_changed()) return;
    fleet.set_fence(l.vehicle_id, l.fence.status());
    refresh_detail(l);
  }

  void fail(Link& l, std::string why) {  // lock held
    l.engage_command.cancel();
    l.engaged = false;
    l.error = std::move(why);
    fleet.set_engagement(l.vehicle_id, Engagement::failed, l.error);
    refresh_detail(l);
  }

  void send_setpoint(Link& l, double v, double omega) {  // lock held
    ml::SetPositionTargetLocalNed sp;
    if (!l.px4()) {
      sp = ml::body_velocity_setpoint(v, omega, l.sysid, l.compid, boot_ms());
    } else {
      // PX4 differential rovers ignore yaw_rate and steer to the velocity direction: point a
      // LOCAL_NED velocity at ψ + ω·T_lookahead; without a pose, straight BODY_NED vx.
      if (auto p = fleet.pose(l.vehicle_id)) {
        const double heading = p->pose.theta + omega * options.px4_heading_lookahead_s;
        sp = ml::local_velocity_setpoint(v * std::cos(heading), v * std::sin(heading), l.sysid,
                                         l.compid, boot_ms());
      } else {
        sp = ml::body_velocity_setpoint(v, 0.0, l.sysid, l.compid, boot_ms());
        sp.type_mask = ml::typemask::kVelocity;
      }
    }
    send(l.ep, {sp});
  }

  // ---- I/O thread ----
  void receive() {
    socket.async_receive_from(asio::buffer(rx), sender,
                              [this](boost::system::error_code ec, std::size_t n) {
                                if (ec == asio::error::operation_aborted || !socket.is_open())
                                  return;
                                if (!ec)
                                  on_datagram(std::span<const std::uint8_t>(rx.data(), n), sender);
                                receive();
                              });
  }

  PerEndpoint& per_endpoint(const std::string& key) {
    auto it = endpoints.find(key);
    if (it != endpoints.end()) return it->second;
    if (endpoints.size() >= kMaxEndpoints) return overflow;  // bounded under a spoofing flood
    return endpoints
        .emplace(key, PerEndpoint{TokenBucket(options.rate_limit_hz, options.rate_burst),
                                  ml::Parser(parser_config)})
        .first->second;
  }

  void on_datagram(std::span<const std::uint8_t> bytes, const udp::endpoint& from) {
    const std::string ep = format_endpoint(from.address().to_string(), from.port());
    const double now = now_s();
    std::vector<std::pair<std::string, ExternalPose>> poses;  // given to the Fleet after unlock
    std::string malformed;
    bool any_ok = false;
    {
      std::lock_guard lock(mu);
      PerEndpoint& pe = per_endpoint(ep);
      if (!pe.bucket.admit(now)) {
        fleet.count_rate_limited(VehicleSource::mavlink, ep);
        return;
      }
      const ml::ParseStats before = pe.parser.stats();
      std::map<int, std::optional<std::string>> resolved;  // one resolve per sysid and datagram
      pe.parser.parse_datagram(bytes, [&](const ml::Frame& f) {
        any_ok = true;
        const int sys = f.header.sysid;
        auto r = resolved.find(sys);
        if (r == resolved.end())
          r = resolved.emplace(sys, fleet.resolve(SenderKey{VehicleSource::mavlink, sys, {}}, ep))
                  .first;
        if (!r->second) {  // unregistered (listed by the Fleet) or no longer registered
          links.erase(sys);
          return;
        }
        Link& l = links.try_emplace(sys, f.header.sysid, options).first->second;
        if (l.vehicle_id != *r->second) {
          if (!l.vehicle_id.empty()) sysid_of.erase(l.vehicle_id);
          l.vehicle_id = *r->second;
        }
        sysid_of[l.vehicle_id] = sys;
        l.ep = from;
        on_frame(l, f, now, poses);
      });
      malformed = describe_parse_errors(before, pe.parser.stats());
    }
    if (any_ok) fleet.count_datagram(VehicleSource::mavlink, ep);
    if (!malformed.empty() || !any_ok)
      fleet.count_malformed(VehicleSource::mavlink, ep,
                            malformed.empty() ? "no MAVLink frame" : malformed);
    // May call forward_state (relay) and a run's pose listener (its decision and commands, which
    // lock mu): not under mu.
    if (!poses.empty()) fleet.update_poses(std::move(poses));
  }

  /// One verified frame from the link's vehicle (lock held). Poses are collected in `poses`.
  void on_frame(Link& l, const ml::Frame& f, double now,
                std::vector<std::pair<std::string, ExternalPose>>& poses) {
    const ml::Message& m = f.message;
    if (const auto* hb = std::get_if<ml::Heartbeat>(&m)) {
      if (hb->autopilot == kAutopilotInvalid) return;  // another GCS / a peripheral on that sysid
      l.compid = f.header.compid;
      l.heartbeat = *hb;
      refresh_detail(l);
    } else if (const auto* att = std::get_if<ml::Attitude>(&m)) {
      l.attitude = *att;
    } else if (const auto* lp = std::get_if<ml::LocalPositionNed>(&m)) {
      if (auto p = pose_from_local(*lp, l.attitude)) poses.emplace_back(l.vehicle_id, *p);
    } else if (const auto* od = std::get_if<ml::Odometry>(&m)) {
      poses.emplace_back(l.vehicle_id, pose_from_odometry(*od));
    } else if (const auto* rq = std::get_if<ml::MissionRequestInt>(&m)) {
      on_mission_request(l, rq->seq, rq->target_system, rq->mission_type, now);
    } else if (const auto* rq1 = std::get_if<ml::MissionRequest>(&m)) {
      // The deprecated float form: answered with MISSION_ITEM_INT all the same (what QGC and
      // MAVSDK do; a vehicle that sends it still takes the _INT item).
      on_mission_request(l, rq1->seq, rq1->target_system, rq1->mission_type, now);
    } else if (const auto* mack = std::get_if<ml::MissionAck>(&m)) {
      on_mission_ack(l, *mack);
      l.fence.on_ack(*mack);
      sync_fence(l);
    } else if (const auto* go = std::get_if<ml::GpsGlobalOrigin>(&m)) {
      on_origin(l, ml::GeoOrigin{go->latitude, go->longitude, go->altitude}, now);
      l.fence.on_origin(ml::GeoOrigin{go->latitude, go->longitude, go->altitude}, l.target(), now,
                        mission_out(l));
      sync_fence(l);
    } else if (const auto* ack = std::get_if<ml::CommandAck>(&m)) {
      on_command_ack(l, *ack, now);
    }
  }

  /// A request of the mission's or the fence's transfer (each ignores the other mission_type).
  void on_mission_request(Link& l, std::uint16_t item, std::uint8_t target, std::uint8_t type,
                          double now) {
    l.upload.on_request(item, target, type, l.target(), now, mission_out(l));
    l.fence.on_request(item, target, type, l.target(), now, mission_out(l));
  }

  /// A COMMAND_ACK goes to the command it answers: the origin request (only noted), the mode
  /// request while no engagement is in flight, else the engagement's current step.
  void on_command_ack(Link& l, const ml::CommandAck& ack, double now) {  // lock held
    if (ack.command == kCmdRequestMessage) {
      if (l.origin_wait.request.active() && ack.result != mav_result::kAccepted &&
          ack.result != mav_result::kInProgress)
        l.origin_wait.refused = "; MAV_CMD_REQUEST_MESSAGE answered " + mav_result_text(ack.result);
      return;
    }
    if (!l.engaging() && l.mode_req.command.awaits(ack)) {
      if (auto done = l.mode_req.command.on_ack(ack, now)) finish_mode_request(l, *done);
      return;
    }
    if (auto done = l.engage_command.on_ack(ack, now)) {
      if (done->accepted())
        next_engage_step(l, now);
      else
        fail(l, l.engage_steps[l.engage_step].name + " " + done->text());
    }
  }

  /// The current step was accepted: the next one goes out at once, or the vehicle is engaged.
  void next_engage_step(Link& l, double now) {  // lock held
    if (++l.engage_step < l.engage_steps.size()) {
      l.engage_command.start(l.engage_steps[l.engage_step].cmd);
      poll_engagement(l, now);
      return;
    }
    l.engaged = true;
    l.error.clear();
    fleet.set_engagement(l.vehicle_id, Engagement::engaged);
    refresh_detail(l);
  }

  void tick() {
    const double now = now_s();
    {
      std::lock_guard lock(mu);
      if (now >= next_heartbeat_s) send_heartbeats(now);
      for (auto& [sys, l] : links) {
        const bool streaming = l.px4() && (l.engaging() || l.engaged);
        poll_engagement(l, now);
        poll_origin_request(l, now);
        if (auto done = l.upload.poll(now, l.target(), mission_out(l)))
          mission_failed(l, done->failure);
        poll_mode_request(l, now);
        l.fence.poll(now, l.target(), mission_out(l));
        sync_fence(l);
        stream_setpoints(l, now, streaming);
      }
    }
    timer.expires_after(std::chrono::milliseconds(20));
    timer.async_wait([this](boost::system::error_code ec) {
      if (!ec) tick();
    });
  }

  /// Our HEARTBEAT, once per endpoint of the registered vehicles (the unregistered are never sent
  /// to). Lock held.
  void send_heartbeats(double now) {
    next_heartbeat_s = now + 1.0 / options.heartbeat_hz;
    ml::Heartbeat hb;
    hb.type = kMavTypeGcs;
    hb.autopilot = kAutopilotInvalid;
    std::set<udp::endpoint> sent;
    for (auto& [sys, l] : links)
      if (!fleet.endpoint(l.vehicle_id).empty() && sent.insert(l.ep).second) send(l.ep, {hb});
  }

  /// The engagement's current step, once the PX4 pre-stream is over (lock held).
  void poll_engagement(Link& l, double now) {
    if (!l.engaging() || now < l.prestream_until_s) return;
    if (auto done = l.engage_command.poll(now, l.target(), command_out(l)))
      fail(l, l.engage_steps[l.engage_step].name + " " + done->text());
  }

  /// PX4 streams setpoints while engaging or engaged: offboard proof of life (> 2 Hz), the live
  /// command, else zero velocity. Otherwise a command whose ttl ran out is followed by one stop
  /// setpoint at once, not after the vehicle's own 3 s timeout. Lock held.
  void stream_setpoints(Link& l, double now, bool streaming) {
    const bool cmd_live = l.last_cmd && now - l.last_cmd_s < l.last_cmd->ttl_s;
    if (streaming && now >= l.next_stream_s) {
      l.next_stream_s = now + 1.0 / options.setpoint_stream_hz;
      send_setpoint(l, cmd_live ? l.last_cmd->v_mps : 0.0,
                    cmd_live ? l.last_cmd->omega_radps : 0.0);
    } else if (!streaming && !cmd_live && !l.stop_sent) {
      send_setpoint(l, 0.0, 0.0);
    }
    if (!cmd_live) l.stop_sent = true;
  }

  // ---- Commander (any thread) ----
  void send_velocity(const std::string& id, const VelocityCommand& cmd) override {
    std::lock_guard lock(mu);
    Link* l = link_by_id(id);
    if (!l) return;
    l->last_cmd = cmd;
    l->last_cmd_s = now_s();
    l->stop_sent = false;
    send_setpoint(*l, cmd.v_mps, cmd.omega_radps);
  }

  void send_stop(const std::string& id) override {
    std::lock_guard lock(mu);
    Link* l = link_by_id(id);
    if (!l) return;
    l->last_cmd.reset();
    l->stop_sent = true;
    send_setpoint(*l, 0.0, 0.0);
    // A leader running its uploaded mission ignores setpoints: stop means HOLD. An upload in
    // progress is abandoned, so that no AUTO follows the stop.
    if (l->upload.active() || l->origin_wait.request.active()) {
      l->upload.cancel();
      l->origin_wait.request.cancel();
      l->mission = "mission upload abandoned: the vehicle was told to stop";
      refresh_detail(*l);
    }
    // An AUTO request sent but not yet acknowledged may have been taken (its ACK lost): HOLD too.
    auto& rq = l->mode_req;
    const bool auto_pending = rq.command.active() && rq.to_auto && rq.command.attempts() > 0;
    if (rq.command.active() && rq.to_auto) rq.command.cancel();
    if ((l->in_auto || auto_pending) && !rq.command.active()) {
      l->in_auto = false;
      const bool px4 = l->px4();
      start_mode_request(*l,
                         set_mode_command(px4 ? kPx4MainAuto : kRoverHold, px4 ? kPx4SubLoiter : 0),
                         false, px4 ? "DO_SET_MODE(AUTO.LOITER)" : "DO_SET_MODE(HOLD)");
    }
  }

  /// The mode that takes setpoints (PX4 OFFBOARD, ArduPilot GUIDED), then arm. The steps go out
  /// from the tick: PX4 takes OFFBOARD only after > 1 s of streamed setpoints, so it streams first.
  void engage(const std::string& id) override {
    std::lock_guard lock(mu);
    Link* l = link_by_id(id);
    if (!l || !l->heartbeat) {
      fleet.set_engagement(id, Engagement::failed,
                           "cannot engage: no MAVLink HEARTBEAT heard from this vehicle yet");
      return;
    }
    const double now = now_s();
    ml::CommandLong arm;
    arm.command = kCmdArmDisarm;
    arm.param[0] = 1.0F;
    l->engage_steps = {l->px4()
                           ? Step{set_mode_command(kPx4MainOffboard, 0), "DO_SET_MODE(OFFBOARD)"}
                           : Step{set_mode_command(kRoverGuided, 0), "DO_SET_MODE(GUIDED)"},
                       Step{arm, "COMPONENT_ARM_DISARM(arm)"}};
    l->engage_step = 0;
    l->engage_command.start(l->engage_steps[0].cmd);
    l->prestream_until_s = l->px4() ? now + options.offboard_prestream_s : now;
    l->next_stream_s = now;
    l->engaged = false;
    l->error.clear();
    // A new engagement (a new run) supersedes what a previous relay run left: no stale HOLD or
    // AUTO request is sent after it, and its mission state is no longer the vehicle's.
    l->upload.cancel();
    l->origin_wait.request.cancel();
    l->mode_req.command.cancel();
    l->in_auto = false;
    l->mission.clear();
    fleet.set_engagement(id, Engagement::pending);
  }

  void forward_state(const std::string& to, const std::string& from,
                     const ExternalPose& state) override {
    std::lock_guard lock(mu);
    Link* dst = link_by_id(to);
    auto src = sysid_of.find(from);
    if (!dst || src == sysid_of.end()) return;
    // The from-vehicle's state as its own autopilot would send it, under its system id.
    const auto [lp, att] = relay_state(state, boot_ms());
    send(dst->ep, {lp, att}, src->second, 1);
  }

  // After a pause (stop → HOLD): the uploaded mission goes on in AUTO from the item it was at
  // (ArduPilot Rover with MIS_RESTART = 0, its default; PX4 AUTO.MISSION keeps the current item
  // too). An upload the stop abandoned is started again, from the route's first waypoint.
  void resume_mission(const std::string& id) override {
    std::optional<MissionSpec> again;
    {
      std::lock_guard lock(mu);
      Link* l = link_by_id(id);
      if (!l || !l->last_mission || l->upload.active() || l->origin_wait.request.active()) return;
      if (!l->mission_ready) {
        again = l->last_mission;
      } else if (options.mission_auto && l->engaged && !l->in_auto) {
        request_auto(*l);
        l->mission = "mission resumed";
        refresh_detail(*l);
      }
    }
    if (again) send_mission(id, *again);
  }

  /// Any run with keep-out zones: they go up as the vehicle's fence, from its EKF origin.
  void send_fence(const std::string& id, const std::vector<Zone>& zones) override {
    std::lock_guard lock(mu);
    Link* l = link_by_id(id);
    if (!l || !l->heartbeat) {
      fleet.set_fence(id, {FenceState::failed,
                           "fence not uploaded: no MAVLink HEARTBEAT heard from this vehicle yet"});
      return;
    }
    const auto g = fleet.gps_origin(id);
    l->fence.start(zones, l->origin, g ? std::optional(geo_origin_of(*g)) : std::nullopt,
                   l->target(), now_s(), mission_out(*l));
    sync_fence(*l);
  }

  /// Relay: the leader gets the route as a global mission, once its EKF origin is known; a
  /// follower gets none (its state says why).
  void send_mission(const std::string& id, const MissionSpec& mission) override {
    std::lock_guard lock(mu);
    Link* l = link_by_id(id);
    if (id != mission.leader) {
      no_upload(id, l,
                "relay follower: its neighbours' states arrive as LOCAL_POSITION_NED + ATTITUDE "
                "with their system "
                "ids; its formation offset must be configured on the vehicle");
      return;
    }
    if (!l || !l->heartbeat) {
      no_upload(id, l, "mission not uploaded: no MAVLink HEARTBEAT heard from this vehicle yet");
      return;
    }
    // ArduPilot keeps item 0 for home and never executes it: a placeholder at the vehicle's
    // position goes first (PX4 executes item 0, so it gets none).
    std::optional<ml::Vec3> home;
    if (!l->px4()) {
      const auto p = fleet.pose(id);
      home = p ? ml::Vec3{p->pose.x, p->pose.y, 0.0} : ml::Vec3{};
    }
    std::vector<ml::Vec3> wps;
    for (const auto& w : mission.waypoints) wps.push_back({w.x, w.y, 0.0});
    // Whatever cannot go out at any origin is said now, not after waiting for the origin.
    std::string err;
    if (ml::global_waypoint_mission(wps, mission.speed_mps, home,
                                    l->origin.value_or(ml::GeoOrigin{}), l->sysid, l->compid, &err)
            .empty()) {
      l->upload.cancel();
      l->origin_wait.request.cancel();
      l->mission = "mission not uploaded: " + err;
      refresh_detail(*l);
      return;
    }
    // A new mission supersedes the previous one and any mode change still pending for it.
    l->upload.cancel();
    l->mode_req.command.cancel();
    l->mission_ready = false;
    l->last_mission = mission;
    auto& w = l->origin_wait;
    w.request.cancel();
    w.waypoints = std::move(wps);
    w.speed_mps = mission.speed_mps;
    w.home = home;
    const auto g = fleet.gps_origin(id);
    w.configured = g ? std::optional<ml::GeoOrigin>(geo_origin_of(*g)) : std::nullopt;
    w.refused.clear();
    if (l->origin)
      start_upload(*l, now_s());
    else
      request_origin(*l, now_s());
  }

  /// Why no mission goes out: in the link's mission state (kept across heartbeats) when the
  /// vehicle has been heard, else straight into the Fleet's detail. Lock held.
  void no_upload(const std::string& id, Link* l, const char* why) {
    if (l) {
      l->mission = why;
      refresh_detail(*l);
    } else {
      fleet.set_detail(id, why);
    }
  }

  // ---- EKF origin (lock held) ----
  /// MAV_CMD_REQUEST_MESSAGE(GPS_GLOBAL_ORIGIN), after SET_GPS_GLOBAL_ORIGIN in the same datagram
  /// when one is configured, resent like a command until the GPS_GLOBAL_ORIGIN arrives.
  void request_origin(Link& l, double now) {
    auto& w = l.origin_wait;
    ml::CommandLong rq;
    rq.command = kCmdRequestMessage;
    rq.param[0] = static_cast<float>(ml::msgid::kGpsGlobalOrigin);
    w.request.start(rq);
    l.mission =
        w.configured
            ? "setting the EKF origin (SET_GPS_GLOBAL_ORIGIN " + ml::origin_text(*w.configured) +
                  ") before the upload"
            : std::string("waiting for the EKF origin (GPS_GLOBAL_ORIGIN) before the upload");
    refresh_detail(l);
    poll_origin_request(l, now);
  }

  void poll_origin_request(Link& l, double now) {
    auto& w = l.origin_wait;
    auto out = [this, &l](const ml::CommandLong& rq) {
      const auto& configured = l.origin_wait.configured;
      if (!configured) {
        send(l.ep, {rq});
        return;
      }
      // ArduPilot takes it only while its EKF has no origin; either way the GPS_GLOBAL_ORIGIN that
      // follows is the origin the vehicle's local frame really uses.
      ml::SetGpsGlobalOrigin set;
      set.latitude = configured->lat_e7;
      set.longitude = configured->lon_e7;
      set.altitude = configured->alt_mm;
      set.target_system = l.sysid;
      send(l.ep, {set, rq});
    };
    const auto done = w.request.poll(now, l.target(), out);
    if (!done) return;
    mission_failed(l,
                   "no EKF origin: no GPS_GLOBAL_ORIGIN after " + std::to_string(done->attempts) +
                       (w.configured ? " SET_GPS_GLOBAL_ORIGIN + MAV_CMD_REQUEST_MESSAGE"
                                     : " MAV_CMD_REQUEST_MESSAGE") +
                       " attempts" + w.refused +
                       " (global mission items need it: a GPS fix, or gps_origin in the scenario)");
  }

  void on_origin(Link& l, const ml::GeoOrigin& o, double now) {
    if (!ml::valid_origin(o)) return;  // not a position: keep waiting (and time out, named)
    l.origin = o;
    if (!l.origin_wait.request.active()) return;
    l.origin_wait.request.cancel();
    start_upload(l, now);
  }

  // ---- mission upload (lock held) ----
  /// The waiting mission as global items from the known origin; MISSION_COUNT goes out.
  void start_upload(Link& l, double now) {
    auto& w = l.origin_wait;
    std::string err;
    auto items = ml::global_waypoint_mission(w.waypoints, w.speed_mps, w.home, *l.origin, l.sysid,
                                             l.compid, &err);
    if (items.empty()) {
      l.mission = "mission not uploaded: " + err;
      refresh_detail(l);
      return;
    }
    l.origin_note.clear();
    if (w.configured && !near_origin(*w.configured, *l.origin))
      l.origin_note = " relative to the vehicle's own EKF origin (" + ml::origin_text(*l.origin) +
                      "), not the configured gps_origin";
    l.mission = "uploading mission (" + std::to_string(items.size()) + " items)" + l.origin_note;
    refresh_detail(l);
    l.upload.start(std::move(items), l.target(), now, mission_out(l));
  }

  void on_mission_ack(Link& l, const ml::MissionAck& a) {
    const auto done = l.upload.on_ack(a);
    if (!done) return;
    if (!done->accepted) {
      mission_failed(l, done->failure);
      return;
    }
    l.mission = "mission uploaded (" + std::to_string(l.upload.size()) + " items)" + l.origin_note;
    l.mission_ready = true;
    if (options.mission_auto && l.engaged) request_auto(l);
    refresh_detail(l);
  }

  void mission_failed(Link& l, const std::string& why) {
    l.upload.cancel();
    l.mission = "mission upload failed: " + why;
    refresh_detail(l);
  }

  // ---- mode requests outside the engagement (lock held) ----
  /// The uploaded mission runs: ArduPilot Rover AUTO, PX4 AUTO.MISSION.
  void request_auto(Link& l) {
    const bool px4 = l.px4();
    start_mode_request(l,
                       set_mode_command(px4 ? kPx4MainAuto : kRoverAuto, px4 ? kPx4SubMission : 0),
                       true, px4 ? "DO_SET_MODE(AUTO.MISSION)" : "DO_SET_MODE(AUTO)");
  }

  /// Replaces any mode request in flight; it goes out at once unless an engagement is in flight.
  void start_mode_request(Link& l, const ml::CommandLong& cmd, bool to_auto, std::string name) {
    l.mode_req.command.start(cmd);
    l.mode_req.name = std::move(name);
    l.mode_req.to_auto = to_auto;
    poll_mode_request(l, now_s());
  }

  void poll_mode_request(Link& l, double now) {
    if (l.engaging()) return;
    if (auto done = l.mode_req.command.poll(now, l.target(), command_out(l)))
      finish_mode_request(l, *done);
  }

  /// The mode request's outcome, appended to the mission state.
  void finish_mode_request(Link& l, const CommandSender::Done& done) {
    const auto& rq = l.mode_req;
    if (done.accepted()) {
      l.in_auto = rq.to_auto;
      l.mission += (rq.to_auto ? ", " : "; stopped: ") + rq.name + " accepted";
    } else {
      l.mission += "; " + rq.name + " " + done.text();
    }
    refresh_detail(l);
  }

  MavlinkSourceOptions options;
  ml::ParserConfig parser_config;
  std::uint64_t last_sign_ts = 0;
  Fleet& fleet;
  asio::io_context io;
  udp::socket socket;
  asio::steady_timer timer;
  std::chrono::steady_clock::time_point t0;
  std::thread thread;
  std::array<std::uint8_t, 65536> rx{};
  udp::endpoint sender;
  std::mutex mu;  // everything below
  std::map<std::string, PerEndpoint> endpoints;
  PerEndpoint overflow{TokenBucket(1000.0, 200.0), ml::Parser()};
  std::map<int, Link> links;
  std::map<std::string, int> sysid_of;
  std::uint8_t seq = 0;
  double next_heartbeat_s = 0;
  bool stopped = false;
  unsigned short port_after_stop = 0;
};

std::unique_ptr<MavlinkSource> MavlinkSource::start(const MavlinkSourceOptions& options,
                                                    Fleet& fleet, std::string* error) {
  auto fail = [&](const std::string& why) -> std::unique_ptr<MavlinkSource> {
    if (error) *error = why;
    return nullptr;
  };
  if (!(options.heartbeat_hz > 0) || !(options.setpoint_stream_hz > 0) ||
      options.command_retries < 0 || !(options.command_timeout_s > 0) ||
      options.gcs_system_id < 1 || options.gcs_system_id > 255 || options.gcs_component_id < 0 ||
      options.gcs_component_id > 255)
    return fail("invalid MAVLink source options");
  if (!options.signing_key.empty() && options.signing_key.size() != 32)
    return fail("MAVLink signing key must be 32 bytes");
  const auto colon = options.bind.rfind(':');
  if (colon == std::string::npos) return fail("bind must be HOST:PORT, got '" + options.bind + "'");
  std::string host = options.bind.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  int port = -1;
  try {
    port = std::stoi(options.bind.substr(colon + 1));
  } catch (...) {}
  if (port < 0 || port > 65535) return fail("bad port in '" + options.bind + "'");
  auto impl = std::make_unique<Impl>(options, fleet);
  boost::system::error_code ec;
  const auto addr = asio::ip::make_address(host, ec);
  if (ec) return fail("bad address in '" + options.bind + "': " + ec.message());
  const udp::endpoint ep(addr, static_cast<unsigned short>(port));
  impl->socket.open(ep.protocol(), ec);
  if (!ec) impl->socket.bind(ep, ec);
  if (ec) return fail("cannot bind " + options.bind + ": " + ec.message());
  Impl* p = impl.get();
  p->receive();
  p->tick();
  p->thread = std::thread([p] { p->io.run(); });
  fleet.set_commander(VehicleSource::mavlink, p);
  return std::unique_ptr<MavlinkSource>(new MavlinkSource(std::move(impl)));
}

MavlinkSource::MavlinkSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MavlinkSource::~MavlinkSource() { stop(); }

void MavlinkSource::stop() {
  if (!impl_ || impl_->stopped) return;
  impl_->stopped = true;
  impl_->fleet.set_commander(VehicleSource::mavlink, nullptr);
  impl_->io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
  boost::system::error_code ec;  // the I/O thread is gone: the socket is ours again
  impl_->timer.cancel();
  impl_->port_after_stop = impl_->socket.local_endpoint(ec).port();
  impl_->socket.close(ec);
}

unsigned short MavlinkSource::port() const {
  if (impl_->stopped) return impl_->port_after_stop;
  boost::system::error_code ec;
  return impl_->socket.local_endpoint(ec).port();
}

}  // namespace agv
