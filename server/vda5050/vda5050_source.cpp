#include "server/vda5050/vda5050_source.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "server/vda5050/message_json.hpp"

namespace agv::vda5050 {

namespace {

std::string address_text(const VehicleAddress& a) { return a.manufacturer + "/" + a.serialNumber; }

/// The vehicle's errors in its own words, one line: "errorType: errorDescription; ...".
std::string errors_text(const std::vector<Error>& errors) {
  std::string out;
  for (const Error& e : errors) {
    if (!out.empty()) out += "; ";
    out += std::string(name_of(e.errorLevel)) + " " + e.errorType;
    if (e.errorDescription && !e.errorDescription->empty()) out += ": " + *e.errorDescription;
  }
  return out;
}

/// Whether an error refuses an order of ours: it refers to the `order` topic (vda-5050-lib and
/// the 2.0 text's errorReferences), or its errorType is one of 2.0's order errors.
bool refuses_order(const Error& e) {
  for (const Reference& r : e.errorReferences)
    if (r.referenceKey == "topic") return r.referenceValue == "order";
  return e.errorType == "orderError" || e.errorType == "orderUpdateError" ||
         e.errorType == "noRouteError";
}

/// The vehicle's errors as the Fleet keeps them (server/link/fleet.hpp VehicleError).
std::vector<VehicleError> fleet_errors(const std::vector<Error>& errors) {
  std::vector<VehicleError> out;
  for (const Error& e : errors) {
    VehicleError v;
    v.type = e.errorType;
    v.fatal = e.errorLevel == ErrorLevel::FATAL;
    v.description = e.errorDescription.value_or("");
    for (const Reference& r : e.errorReferences)
      v.references += (v.references.empty() ? "" : ", ") + r.referenceKey + "=" + r.referenceValue;
    v.order_rejection = refuses_order(e);
    out.push_back(std::move(v));
  }
  return out;
}

/// The first issue of a refused message, for the Fleet's counters.
std::string problem_text(const Problem& p) {
  std::string out = p.detail;
  if (!p.issues.empty()) out += " (" + p.issues[0].pointer + ": " + p.issues[0].detail + ")";
  return out;
}

}  // namespace

bool map_accepted(std::string_view pose_map, std::string_view scenario_map) {
  return scenario_map.empty() || pose_map.empty() || pose_map == scenario_map;
}

Vda5050Source::Vda5050Source(Vda5050SourceOptions options, Fleet& fleet)
    : options_(std::move(options)), fleet_(fleet) {
  const MqttUrl& u = options_.mqtt.url;
  endpoint_ = (u.tls ? "mqtts://" : "mqtt://") + u.host + ":" + std::to_string(u.port);
}

Result<std::unique_ptr<Vda5050Source>> Vda5050Source::start(Vda5050SourceOptions options,
                                                            Fleet& fleet) {
  if (options.mqtt.client_id.empty()) options.mqtt.client_id = "agv-station-master";
  std::unique_ptr<Vda5050Source> source(new Vda5050Source(std::move(options), fleet));
  Vda5050Source* raw = source.get();
  auto client = MqttClient::start(
      raw->options_.mqtt,
      [raw](const std::string& topic, std::string_view payload) {
        raw->on_message(topic, payload);
      },
      [raw](bool connected, const std::string& reason) {
        if (connected)
          spdlog::info("vda5050: connected to {}", raw->endpoint_);
        else
          spdlog::warn("vda5050: broker {} lost: {}", raw->endpoint_, reason);
      });
  if (!client.ok()) return std::move(client).take_problem();
  raw->client_ = std::move(*client);
  for (const Topic t : {Topic::state, Topic::visualization, Topic::connection}) {
    const Status s =
        raw->client_->subscribe(wildcard_of(raw->options_.interfaceName, t), qos_of(t));
    if (!s.ok()) return s.problem();
  }
  fleet.set_commander(VehicleSource::vda5050, raw);
  raw->plugged_ = true;
  return source;
}

Vda5050Source::~Vda5050Source() { stop(); }

void Vda5050Source::stop() {
  if (plugged_) fleet_.set_commander(VehicleSource::vda5050, nullptr);  // waits for calls in flight
  plugged_ = false;
  if (client_) client_->stop();
}

Vda5050SourceStats Vda5050Source::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

bool Vda5050Source::connected() const { return client_ && client_->connected(); }

Vda5050Source::Peer& Vda5050Source::peer(const std::string& address) {
  auto it = peers_.find(address);
  if (it == peers_.end()) it = peers_.emplace(address, Peer{}).first;
  return it->second;
}

void Vda5050Source::on_message(const std::string& topic, std::string_view payload) {
  const std::optional<ParsedTopic> t = parse_topic(topic);
  {
    std::lock_guard lock(mutex_);
    ++stats_.messages;
  }
  if (!t || t->address.interfaceName != options_.interfaceName) return;
  const std::string address = address_text(t->address);
  const std::optional<std::string> id =
      fleet_.resolve(SenderKey{VehicleSource::vda5050, 0, address}, endpoint_);
  if (!id) {
    std::lock_guard lock(mutex_);
    ++stats_.unregistered;
    return;
  }
  auto refused = [&](const Problem& p) {
    fleet_.count_malformed(VehicleSource::vda5050, endpoint_, address + " " + problem_text(p));
    std::lock_guard lock(mutex_);
    ++stats_.malformed;
  };
  fleet_.count_datagram(VehicleSource::vda5050, endpoint_);
  switch (t->topic) {
    case Topic::state:
      if (auto m = parse_state(payload); m.ok())
        on_state(*id, address, *m);
      else
        refused(m.problem());
      break;
    case Topic::visualization:
      if (auto m = parse_visualization(payload); m.ok())
        on_visualization(*id, address, *m);
      else
        refused(m.problem());
      break;
    case Topic::connection:
      if (auto m = parse_connection(payload); m.ok())
        on_connection(*id, address, *m);
      else
        refused(m.problem());
      break;
    default:
      break;  // not subscribed
  }
}

void Vda5050Source::on_state(const std::string& id, const std::string& address, const State& s) {
  std::vector<VehicleError> errors = fleet_errors(s.errors);
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    Peer& p = peer(address);
    changed = p.last_errors != errors;
    if (changed) p.last_errors = errors;
  }
  if (changed) {
    const std::string text = errors_text(s.errors);
    fleet_.set_detail(id, text.empty() ? "no errors" : text);
    fleet_.set_errors(id, std::move(errors));  // the run's events and alarms (LiveLoop)
  }
  if (s.agvPosition) feed_pose(id, address, *s.agvPosition, s.velocity);
}

void Vda5050Source::on_visualization(const std::string& id, const std::string& address,
                                     const Visualization& v) {
  if (v.agvPosition) feed_pose(id, address, *v.agvPosition, v.velocity);
}

void Vda5050Source::on_connection(const std::string& id, const std::string& address,
                                  const Connection& c) {
  const bool online = c.connectionState == ConnectionState::ONLINE;
  {
    std::lock_guard lock(mutex_);
    Peer& p = peer(address);
    // Back after a broken connection (a clean session: what was sent meanwhile is lost): its
    // pause mode is not known, so the next stop sends startPause again.
    if (online && !p.online) p.paused = false;
    p.online = online;
  }
  fleet_.set_detail(id, "connection " + std::string(name_of(c.connectionState)));
}

void Vda5050Source::feed_pose(const std::string& id, const std::string& address,
                              const AgvPosition& p, const std::optional<Velocity>& v) {
  if (!p.positionInitialized) return;  // the vehicle does not know where it is
  {
    std::lock_guard lock(mutex_);
    if (!peer(address).online) {  // OFFLINE / CONNECTIONBROKEN: silence, for the watchdog
      ++stats_.offline;
      return;
    }
  }
  if (!map_accepted(p.mapId, fleet_.map_name(id))) {
    std::lock_guard lock(mutex_);
    ++stats_.off_map;
    return;
  }
  {
    std::lock_guard lock(mutex_);
    peer(address).map_id = p.mapId;
  }
  ExternalPose pose;
  pose.pose = {p.x, p.y, p.theta};
  if (v && v->vx && v->omega) {
    pose.velocity = {*v->vx, *v->omega};
    pose.has_velocity = true;
  }
  fleet_.update_pose(id, pose);
  std::lock_guard lock(mutex_);
  ++stats_.poses;
}

std::string Vda5050Source::address_of(const std::string& vehicle_id) const {
  for (const ExternalVehicleStatus& s : fleet_.vehicles())
    if (s.id == vehicle_id && s.source == VehicleSource::vda5050) return s.body;
  return {};
}

bool Vda5050Source::send_instant_action(const std::string& vehicle_id, std::string_view type) {
  const std::string address = address_of(vehicle_id);
  const std::size_t slash = address.find('/');
  if (slash == std::string::npos || !client_) return false;
  VehicleAddress a{options_.interfaceName, address.substr(0, slash), address.substr(slash + 1)};
  InstantActions m;
  {
    std::lock_guard lock(mutex_);
    m.header = headers_of(address, a).next(Topic::instantActions);
    Action action;
    action.actionType = std::string(type);
    action.actionId = "agv-station-" + std::to_string(next_action_++);
    action.blockingType = BlockingType::HARD;
    m.actions.push_back(std::move(action));
  }
  const Status s = client_->publish(topic_of(a, Topic::instantActions), serialize(m),
                                    qos_of(Topic::instantActions), retained(Topic::instantActions));
  std::lock_guard lock(mutex_);
  if (!s.ok()) {
    ++stats_.send_errors;
    return false;
  }
  ++stats_.instant_actions;
  return true;
}

void Vda5050Source::send_velocity(const std::string& vehicle_id, const VelocityCommand& cmd) {
  (void)cmd;
  resume_mission(vehicle_id);
}

void Vda5050Source::set_paused(const std::string& vehicle_id, bool paused) {
  const std::string address = address_of(vehicle_id);
  if (address.empty()) return;
  {
    std::lock_guard lock(mutex_);
    if (peer(address).paused == paused) return;  // sent once per change
  }
  // 2.0: startPause activates the pause mode, stopPause deactivates it. Not sent (broker away):
  // tried again at the next stop / command.
  if (!send_instant_action(vehicle_id, paused ? "startPause" : "stopPause")) return;
  std::lock_guard lock(mutex_);
  peer(address).paused = paused;
}

void Vda5050Source::send_stop(const std::string& vehicle_id) { set_paused(vehicle_id, true); }

void Vda5050Source::resume_mission(const std::string& vehicle_id) { set_paused(vehicle_id, false); }

void Vda5050Source::cancel_order(const std::string& vehicle_id) {
  send_instant_action(vehicle_id, "cancelOrder");
}

void Vda5050Source::engage(const std::string& vehicle_id) {
  fleet_.set_engagement(vehicle_id, Engagement::engaged, "VDA 5050: no arming");
}

void Vda5050Source::send_mission(const std::string& vehicle_id, const MissionSpec& mission) {
  set_paused(vehicle_id, false);  // a vehicle the last run left paused would not drive the order
  const std::optional<ExternalPose> own = fleet_.pose(vehicle_id);
  const std::optional<ExternalPose> leader = fleet_.pose(mission.leader);
  const std::string address = address_of(vehicle_id);
  std::string map_id = fleet_.map_name(vehicle_id);
  std::optional<Order> order;
  {
    std::lock_guard lock(mutex_);
    if (map_id.empty()) map_id = peer(address).map_id;  // no map named: the vehicle's own
    if (vehicle_id == mission.leader) {
      leader_ = mission.leader;
      order = formation_.leader_order(vehicle_id, leader ? leader->pose : Pose2{NAN, 0, 0}, mission,
                                      map_id);
    } else {
      for (std::size_t k = 0; k < mission.followers.size(); ++k)
        if (mission.followers[k] == vehicle_id && k < mission.formation.offsets.size() && own &&
            leader)
          order = formation_.follower_order(vehicle_id, own->pose, mission.formation.offsets[k],
                                            leader->pose, map_id);
    }
  }
  if (order) publish_order(vehicle_id, std::move(*order));
}

void Vda5050Source::forward_state(const std::string& to, const std::string& from,
                                  const ExternalPose& state) {
  {
    std::lock_guard lock(mutex_);
    if (from != leader_) return;  // the slots are the leader's: other edges carry nothing here
  }
  const std::string address = address_of(to);
  std::optional<Order> update;
  {
    std::lock_guard lock(mutex_);
    // An update sent to a vehicle that is away is lost, and the next one would stitch on a base
    // it never got (vda-5050-lib: "stitching order base not extending active order base"):
    // its order grows again when it is back, from the last base it received.
    if (auto it = peers_.find(address); it != peers_.end() && !it->second.online) return;
    update = formation_.on_leader_pose(to, state.pose);
  }
  if (!update || !publish_order(to, std::move(*update))) return;
  const std::int64_t latency_ns = Fleet::to_ns(Fleet::Clock::now()) - state.rx_ns;
  std::lock_guard lock(mutex_);
  ++stats_.order_updates;
  stats_.order_latency_ns_sum += static_cast<std::uint64_t>(std::max<std::int64_t>(latency_ns, 0));
  stats_.order_latency_ns_max =
      std::max(stats_.order_latency_ns_max,
               static_cast<std::uint64_t>(std::max<std::int64_t>(latency_ns, 0)));
}

bool Vda5050Source::publish_order(const std::string& vehicle_id, Order order) {
  const std::string address = address_of(vehicle_id);
  const std::size_t slash = address.find('/');
  if (slash == std::string::npos || !client_) return false;
  VehicleAddress a{options_.interfaceName, address.substr(0, slash), address.substr(slash + 1)};
  {
    std::lock_guard lock(mutex_);
    order.header = headers_of(address, a).next(Topic::order);
  }
  const Status s = client_->publish(topic_of(a, Topic::order), serialize(order),
                                    qos_of(Topic::order), retained(Topic::order));
  std::lock_guard lock(mutex_);
  ++(s.ok() ? stats_.orders : stats_.send_errors);
  return s.ok();
}

HeaderCounter& Vda5050Source::headers_of(const std::string& address, const VehicleAddress& a) {
  Peer& p = peer(address);
  if (!p.headers) p.headers = std::make_unique<HeaderCounter>(a.manufacturer, a.serialNumber);
  return *p.headers;
}

}  // namespace agv::vda5050
