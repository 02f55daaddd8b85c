#include "server/link/fleet.hpp"
#include "server/core/clock.hpp"

#include <algorithm>

namespace agv {

namespace {

std::string sender_name(const SenderKey& k) {
  return k.source == VehicleSource::mavlink ? "sysid " + std::to_string(k.system_id)
                                            : "body " + k.body;
}

}  // namespace

const char* to_string(LinkState s) { return enum_name(kLinkStateNames, s); }

const char* to_string(Engagement e) { return enum_name(kEngagementNames, e); }

const char* to_string(FenceState f) { return enum_name(kFenceStateNames, f); }

bool TokenBucket::admit(double now_s) {
  if (last_s_ >= 0.0 && now_s > last_s_)
    tokens_ = std::min(burst_, tokens_ + (now_s - last_s_) * rate_);
  if (last_s_ < 0.0 || now_s > last_s_) last_s_ = now_s;
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

std::string format_endpoint(const std::string& address, unsigned short port) {
  if (address.find(':') != std::string::npos) return "[" + address + "]:" + std::to_string(port);
  return address + ":" + std::to_string(port);
}

Fleet::Fleet(WatchdogParams watchdog) : watchdog_(watchdog) {}

std::int64_t Fleet::to_ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

void Fleet::register_vehicles(const std::vector<ExternalVehicle>& vehicles) {
  std::lock_guard lock(mutex_);
  std::map<std::string, Entry> next;
  for (const ExternalVehicle& x : vehicles) {
    const VehicleSpec& v = x.spec;
    if (v.source == VehicleSource::sim) continue;
    Entry e;
    if (auto it = vehicles_.find(v.id);
        it != vehicles_.end() && it->second.status.source == v.source &&
        it->second.status.system_id == x.link.system_id && it->second.status.body == x.body_name())
      e = it->second;  // same vehicle: keep what was heard
    e.status.id = v.id;
    e.status.source = v.source;
    e.status.system_id = x.link.system_id;
    e.status.body = x.body_name();
    e.autopilot = x.link.autopilot;
    e.gps_origin = x.link.gps_origin;
    e.map_name = x.map_name;
    next.emplace(v.id, std::move(e));
  }
  vehicles_ = std::move(next);
}

std::optional<GpsOrigin> Fleet::gps_origin(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end()) return std::nullopt;
  return it->second.gps_origin;
}

std::string Fleet::map_name(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  return it == vehicles_.end() ? std::string() : it->second.map_name;
}

void Fleet::set_commander(VehicleSource source, Commander* commander) {
  std::unique_lock lock(mutex_);
  Commander* old = nullptr;
  if (auto it = commanders_.find(source); it != commanders_.end()) old = it->second;
  if (commander)
    commanders_[source] = commander;
  else
    commanders_.erase(source);
  // The caller may destroy the old commander once we return: wait for the calls into it that
  // other threads made outside the lock (new ones cannot start: it is no longer in the table).
  if (old && old != commander)
    idle_cv_.wait(lock, [&] { return in_flight_.find(old) == in_flight_.end(); });
}

Commander* Fleet::acquire_for(const std::string& vehicle_id) {
  Commander* c = commander_for(vehicle_id);
  if (c) ++in_flight_[c];
  return c;
}

void Fleet::release(Commander* c) {
  std::lock_guard lock(mutex_);
  auto it = in_flight_.find(c);
  if (it != in_flight_.end() && --it->second == 0) {
    in_flight_.erase(it);
    idle_cv_.notify_all();
  }
}

/// Releases calls acquired with acquire_for when it leaves scope, even if a commander throws.
struct Fleet::Release {
  Fleet* fleet;
  std::vector<Commander*> commanders;
  ~Release() {
    for (Commander* c : commanders) fleet->release(c);
  }
};

// By value: the names are moved into the table.
void Fleet::set_relay_edges(std::vector<std::pair<std::string, std::string>>
                                to_from) {  // NOLINT(performance-unnecessary-value-param)
  std::lock_guard lock(mutex_);
  relay_.clear();
  for (auto& [to, from] : to_from) relay_.emplace(std::move(from), std::move(to));
}

std::optional<std::string> Fleet::resolve(const SenderKey& key, const std::string& endpoint) {
  std::lock_guard lock(mutex_);
  for (auto& [id, e] : vehicles_) {
    const auto& s = e.status;
    if (s.source != key.source) continue;
    const bool match =
        key.source == VehicleSource::mavlink ? s.system_id == key.system_id : s.body == key.body;
    if (!match) continue;
    e.status.endpoint = endpoint;
    return id;
  }
  const std::string k =
      std::string(to_string(key.source)) + "/" + sender_name(key) + "@" + endpoint;
  auto found = unregistered_.find(k);
  if (found == unregistered_.end()) {
    if (unregistered_.size() >= kMaxListed) {  // bounded: a spoofing flood cannot grow memory
      ++overflow_;
      return std::nullopt;
    }
    found = unregistered_.emplace(k, UnregisteredSender{}).first;
  }
  UnregisteredSender& u = found->second;
  u.key = key;
  u.endpoint = endpoint;
  ++u.datagrams;
  u.last_seen_wall_ms = wall_ms();
  return std::nullopt;
}

std::string Fleet::endpoint(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  return it == vehicles_.end() ? std::string() : it->second.status.endpoint;
}

Fleet::RelayTargets Fleet::acquire_relay_targets(const std::string& from) {
  RelayTargets out;
  auto [lo, hi] = relay_.equal_range(from);
  for (auto r = lo; r != hi; ++r)
    if (Commander* c = acquire_for(r->second)) out.emplace_back(c, r->second);
  return out;
}

void Fleet::forward_to(const RelayTargets& targets, const std::string& from,
                       const ExternalPose& state) {
  Release done{this, {}};
  for (const auto& t : targets) done.commanders.push_back(t.first);
  for (const auto& [c, to] : targets) c->forward_state(to, from, state);
}

void Fleet::update_pose(const std::string& vehicle_id, ExternalPose pose) {
  std::vector<std::pair<std::string, ExternalPose>> one;
  one.emplace_back(vehicle_id, pose);
  update_poses(std::move(one));
}

// By value: the poses are stamped (rx_ns, seq) in place before they are stored.
void Fleet::update_poses(std::vector<std::pair<std::string, ExternalPose>>
                             poses) {  // NOLINT(performance-unnecessary-value-param)
  std::vector<RelayTargets> forward;
  std::vector<std::pair<std::string, ExternalPose>> accepted;
  std::vector<std::string> ids;
  std::vector<Listener*> offered;
  {
    std::lock_guard lock(mutex_);
    const std::int64_t rx = to_ns(Clock::now());
    for (auto& [vehicle_id, pose] : poses) {
      auto it = vehicles_.find(vehicle_id);
      if (it == vehicles_.end()) continue;
      if (pose.rx_ns == 0) pose.rx_ns = rx;
      ExternalVehicleStatus& s = it->second.status;
      pose.seq = s.pose ? s.pose->seq + 1 : 1;
      s.pose = pose;
      s.last_seen_wall_ms = wall_ms();
      ++updates_;
      forward.push_back(acquire_relay_targets(vehicle_id));
      ids.push_back(vehicle_id);
      accepted.emplace_back(std::move(vehicle_id), pose);
    }
    if (ids.empty()) return;
    for (auto& [token, l] : listeners_)
      if (!l.removed) {
        ++l.in_flight;
        offered.push_back(&l);
      }
  }
  for (std::size_t k = 0; k < accepted.size(); ++k)
    forward_to(forward[k], accepted[k].first, accepted[k].second);
  bool handled = false;
  for (Listener* l : offered) handled = l->fn(ids) || handled;
  if (!offered.empty()) {
    {
      std::lock_guard lock(mutex_);
      for (Listener* l : offered) --l->in_flight;
    }
    idle_cv_.notify_all();
  }
  if (!handled) pose_cv_.notify_all();
}

std::size_t Fleet::relay_state(const std::string& from, const ExternalPose& state) {
  RelayTargets forward;
  {
    std::lock_guard lock(mutex_);
    forward = acquire_relay_targets(from);
  }
  forward_to(forward, from, state);
  return forward.size();
}

void Fleet::set_detail(const std::string& vehicle_id, std::string detail) {
  std::lock_guard lock(mutex_);
  if (auto it = vehicles_.find(vehicle_id); it != vehicles_.end())
    it->second.status.detail = std::move(detail);
}

void Fleet::set_errors(const std::string& vehicle_id, std::vector<VehicleError> errors) {
  std::lock_guard lock(mutex_);
  if (auto it = vehicles_.find(vehicle_id); it != vehicles_.end())
    it->second.errors = std::move(errors);
}

std::vector<VehicleError> Fleet::errors(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  return it == vehicles_.end() ? std::vector<VehicleError>{} : it->second.errors;
}

void Fleet::set_engagement(const std::string& vehicle_id, Engagement e, std::string detail) {
  std::lock_guard lock(mutex_);
  if (auto it = vehicles_.find(vehicle_id); it != vehicles_.end()) {
    it->second.status.engagement = e;
    if (!detail.empty()) it->second.status.detail = std::move(detail);
  }
}

void Fleet::set_fence(const std::string& vehicle_id, FenceStatus fence) {
  std::lock_guard lock(mutex_);
  if (auto it = vehicles_.find(vehicle_id); it != vehicles_.end())
    it->second.status.fence = std::move(fence);
}

SourceCounters* Fleet::counter_for(VehicleSource source, const std::string& endpoint) {
  const std::string k = std::string(to_string(source)) + "/" + endpoint;
  auto it = counters_.find(k);
  if (it == counters_.end()) {
    if (counters_.size() >= kMaxListed) {
      ++overflow_;
      return nullptr;
    }
    it = counters_.emplace(k, SourceCounters{}).first;
    it->second.source = source;
    it->second.endpoint = endpoint;
  }
  it->second.last_seen_wall_ms = wall_ms();
  return &it->second;
}

std::uint64_t Fleet::listing_overflow() const {
  std::lock_guard lock(mutex_);
  return overflow_;
}

void Fleet::count_datagram(VehicleSource source, const std::string& endpoint) {
  std::lock_guard lock(mutex_);
  if (SourceCounters* c = counter_for(source, endpoint)) ++c->datagrams;
}

void Fleet::count_malformed(VehicleSource source, const std::string& endpoint, std::string why) {
  std::lock_guard lock(mutex_);
  if (SourceCounters* c = counter_for(source, endpoint)) {
    ++c->malformed;
    c->last_error = std::move(why);
  }
}

void Fleet::count_rate_limited(VehicleSource source, const std::string& endpoint) {
  std::lock_guard lock(mutex_);
  if (SourceCounters* c = counter_for(source, endpoint)) ++c->rate_limited;
}

std::optional<ExternalPose> Fleet::pose(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end()) return std::nullopt;
  return it->second.status.pose;
}

LinkState Fleet::link(const std::string& vehicle_id, Clock::time_point now) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end() || !it->second.status.pose) return LinkState::unknown;
  const double age_s = static_cast<double>(to_ns(now) - it->second.status.pose->rx_ns) * 1e-9;
  if (age_s >= watchdog_.lost_after_s) return LinkState::lost;
  if (age_s >= watchdog_.stale_after_s) return LinkState::stale;
  return LinkState::ok;
}

std::uint64_t Fleet::pose_updates() const {
  std::lock_guard lock(mutex_);
  return updates_;
}

std::uint64_t Fleet::wait_for_pose(std::uint64_t seen, Clock::time_point deadline) {
  std::unique_lock lock(mutex_);
  const std::uint64_t interrupts = interrupts_;
  pose_cv_.wait_until(lock, deadline, [&] { return updates_ > seen || interrupts_ != interrupts; });
  return updates_;
}

std::uint64_t Fleet::add_pose_listener(PoseListener listener) {
  std::lock_guard lock(mutex_);
  const std::uint64_t token = next_listener_++;
  listeners_[token].fn = std::move(listener);
  return token;
}

void Fleet::remove_pose_listener(std::uint64_t token) {
  std::unique_lock lock(mutex_);
  auto it = listeners_.find(token);
  if (it == listeners_.end()) return;
  it->second.removed = true;
  idle_cv_.wait(lock, [&] { return it->second.in_flight == 0; });
  listeners_.erase(it);
}

void Fleet::interrupt() {
  {
    std::lock_guard lock(mutex_);
    ++interrupts_;
  }
  pose_cv_.notify_all();
}

Commander* Fleet::commander_for(const std::string& vehicle_id) const {
  auto it = vehicles_.find(vehicle_id);
  if (it == vehicles_.end()) return nullptr;
  auto c = commanders_.find(it->second.status.source);
  return c == commanders_.end() ? nullptr : c->second;
}

template <class Locked, class Call>
bool Fleet::through_commander(const std::string& vehicle_id, Locked&& locked, Call&& call) {
  Commander* c = nullptr;
  {
    std::lock_guard lock(mutex_);
    c = acquire_for(vehicle_id);
    if (!c) return false;
    locked(vehicles_.find(vehicle_id)->second.status);
  }
  Release done{this, {c}};
  call(*c);
  return true;
}

bool Fleet::command(const std::string& vehicle_id, const VelocityCommand& cmd) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus& s) { ++s.commands_sent; },
      [&](Commander& c) { c.send_velocity(vehicle_id, cmd); });
}

bool Fleet::stop(const std::string& vehicle_id) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus& s) { ++s.commands_sent; },
      [&](Commander& c) { c.send_stop(vehicle_id); });
}

bool Fleet::engage(const std::string& vehicle_id) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus& s) { s.engagement = Engagement::pending; },
      [&](Commander& c) { c.engage(vehicle_id); });
}

bool Fleet::send_mission(const std::string& vehicle_id, const MissionSpec& mission) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus&) {},
      [&](Commander& c) { c.send_mission(vehicle_id, mission); });
}

bool Fleet::resume_mission(const std::string& vehicle_id) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus&) {},
      [&](Commander& c) { c.resume_mission(vehicle_id); });
}

bool Fleet::send_fence(const std::string& vehicle_id, const std::vector<Zone>& zones) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus&) {},
      [&](Commander& c) { c.send_fence(vehicle_id, zones); });
}

FenceStatus Fleet::fence(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  return it == vehicles_.end() ? FenceStatus{} : it->second.status.fence;
}

bool Fleet::cancel_order(const std::string& vehicle_id) {
  return through_commander(
      vehicle_id, [](ExternalVehicleStatus& s) { ++s.commands_sent; },
      [&](Commander& c) { c.cancel_order(vehicle_id); });
}

Engagement Fleet::engagement(const std::string& vehicle_id) const {
  std::lock_guard lock(mutex_);
  auto it = vehicles_.find(vehicle_id);
  return it == vehicles_.end() ? Engagement::idle : it->second.status.engagement;
}

std::vector<ExternalVehicleStatus> Fleet::vehicles(Clock::time_point now) const {
  std::vector<ExternalVehicleStatus> out;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, e] : vehicles_) out.push_back(e.status);
  }
  for (auto& s : out) s.link = link(s.id, now);
  return out;
}

std::vector<UnregisteredSender> Fleet::unregistered() const {
  std::lock_guard lock(mutex_);
  std::vector<UnregisteredSender> out;
  for (const auto& [k, u] : unregistered_) out.push_back(u);
  return out;
}

std::vector<SourceCounters> Fleet::counters() const {
  std::lock_guard lock(mutex_);
  std::vector<SourceCounters> out;
  for (const auto& [k, c] : counters_) out.push_back(c);
  return out;
}

}  // namespace agv
