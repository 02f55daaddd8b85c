// The Foxglove WebSocket protocol without sockets: channels from snapshots, messages of a
// snapshot, one client's subscriptions.
#include "server/foxglove/live.hpp"

#include <cmath>

#include "server/telemetry/telemetry_csv.hpp"

namespace agv::foxglove {

namespace {

using nlohmann::json;

std::shared_ptr<const std::string> shared(const json& j) {
  return std::make_shared<const std::string>(j.dump());
}

std::uint64_t snapshot_ns(const Snapshot& s) { return unix_ms_to_ns(s.wall_ms); }

/// The world (RunView) of each vehicle of the snapshot, "" for the idle scenario.
std::string world_of(const Snapshot& s, std::size_t i) {
  const RunView* r = s.run_of_vehicle(i);
  return r == nullptr ? std::string{} : r->run_id;
}

json laser_scan(std::uint64_t t_ns, const std::string& vehicle_id, const VfhSnapshot& v) {
  // A beam with no return (NaN here) goes out as 0: the schema wants a number and JSON has no
  // infinity (REP 117's "no detection"), so the 3D panel draws it at the sensor, not in the world.
  json ranges = json::array();
  for (const float r : v.scan_ranges)
    ranges.push_back(std::isfinite(r) ? static_cast<double>(r) : 0.0);
  const double n = static_cast<double>(v.scan_ranges.size());
  return {{"timestamp", stamp(t_ns)},
          {"frame_id", vehicle_id},
          {"pose",
           {{"position", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}}},
            {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}}}}},
          {"start_angle", v.scan_angle_min_rad},
          {"end_angle", v.scan_angle_min_rad + v.scan_angle_step_rad * std::max(n - 1.0, 0.0)},
          {"ranges", std::move(ranges)},
          {"intensities", json::array()}};
}

}  // namespace

// --- catalog ---------------------------------------------------------------------------------

LiveCatalog::LiveCatalog() {
  const std::string every{kEveryWorld};
  add(every, std::string{kTransformsTopic}, SchemaKind::frame_transforms);
  add(every, std::string{kSceneTopic}, SchemaKind::scene_update);
  add(every, std::string{kGridTopic}, SchemaKind::grid);
  add(every, std::string{kEventsTopic}, SchemaKind::log);
}

std::uint32_t LiveCatalog::add(const std::string& world, std::string topic, SchemaKind schema) {
  const std::uint32_t id = next_id_++;
  by_key_[{world, topic}] = id;
  by_id_[id] = LiveChannel{id, std::move(topic), schema, world};
  return id;
}

LiveCatalog::Delta LiveCatalog::update(const Snapshot& s) {
  std::set<std::pair<std::string, std::string>> wanted;
  for (std::size_t i = 0; i < s.vehicles.size(); ++i) {
    const std::string world = world_of(s, i);
    const std::string& id = s.vehicles[i].id;
    for (const std::string& t : {pose_topic(id), state_topic(id), scan_topic(id)})
      wanted.insert({world, t});
  }
  Delta d;
  for (auto it = by_key_.begin(); it != by_key_.end();) {
    if (it->first.first == kEveryWorld || wanted.count(it->first) > 0) {
      ++it;
      continue;
    }
    d.removed.push_back(it->second);
    by_id_.erase(it->second);
    it = by_key_.erase(it);
  }
  for (const auto& [world, topic] : wanted) {
    if (by_key_.count({world, topic}) > 0) continue;
    const SchemaKind kind = topic.ends_with("/pose")    ? SchemaKind::pose_in_frame
                            : topic.ends_with("/state") ? SchemaKind::vehicle_state
                                                        : SchemaKind::laser_scan;
    d.added.push_back(by_id_.at(add(world, topic, kind)));
  }
  return d;
}

std::vector<LiveChannel> LiveCatalog::all() const {
  std::vector<LiveChannel> out;
  for (const auto& [id, c] : by_id_) out.push_back(c);
  return out;
}

std::optional<LiveChannel> LiveCatalog::find(std::uint32_t id) const {
  const auto it = by_id_.find(id);
  if (it == by_id_.end()) return std::nullopt;
  return it->second;
}

std::optional<std::uint32_t> LiveCatalog::id_of(const std::string& world,
                                                const std::string& topic) const {
  const auto it = by_key_.find({world, topic});
  if (it == by_key_.end()) return std::nullopt;
  return it->second;
}

// --- messages --------------------------------------------------------------------------------

std::vector<LiveMessage> live_messages(const Snapshot& s, const LiveCatalog& catalog,
                                       const SceneLookup& scenes, bool with_world, bool with_grid) {
  std::vector<LiveMessage> out;
  const std::uint64_t t = snapshot_ns(s);
  const std::string every{kEveryWorld};
  const auto put = [&](const std::string& world, const std::string& topic, const json& m) {
    if (auto id = catalog.id_of(world, topic)) out.push_back({*id, t, shared(m)});
  };
  std::vector<SampleRow> rows;
  for (std::size_t i = 0; i < s.vehicles.size(); ++i) {
    const VehicleState& v = s.vehicles[i];
    const std::string world = world_of(s, i);
    const RunView* r = s.run_of_vehicle(i);
    SampleRow row = sample_of(world, r == nullptr ? s.sim_time_s : r->sim_time_s, v);
    put(world, pose_topic(v.id), pose_in_frame(t, row));
    put(world, state_topic(v.id), vehicle_state(row, to_string(v.role)));
    rows.push_back(std::move(row));
  }
  for (const VfhSnapshot& v : s.vfh)
    for (std::size_t i = 0; i < s.vehicles.size(); ++i)
      if (s.vehicles[i].id == v.vehicle_id && !v.scan_ranges.empty())
        put(world_of(s, i), scan_topic(v.vehicle_id), laser_scan(t, v.vehicle_id, v));
  put(every, std::string{kTransformsTopic}, frame_transforms(t, rows));
  static const WorldScene kEmpty{};
  bool first_world = true;
  for (const RunView& w : s.runs) {
    const WorldScene* found = scenes ? scenes(w.run_id, w.scenario) : nullptr;
    const WorldScene& scene = found != nullptr ? *found : kEmpty;
    const std::string world_id = w.run_id.empty() ? std::string{"idle"} : w.run_id;
    std::vector<SampleRow> mine(
        rows.begin() + static_cast<std::ptrdiff_t>(w.first_vehicle),
        rows.begin() +
            static_cast<std::ptrdiff_t>(std::min(rows.size(), w.first_vehicle + w.vehicle_count)));
    std::string leader;
    for (std::size_t i = w.first_vehicle;
         i < w.first_vehicle + w.vehicle_count && i < s.vehicles.size(); ++i)
      if (s.vehicles[i].role == VehicleRole::leader) leader = s.vehicles[i].id;
    json update = scene_formation(t, w.sim_time_s, scene.world, mine, leader);
    update["entities"][0]["id"] = "formation/" + world_id;
    if (with_world) {
      std::vector<SceneVehicle> bodies;
      for (std::size_t i = w.first_vehicle;
           i < w.first_vehicle + w.vehicle_count && i < s.vehicles.size(); ++i)
        bodies.push_back({s.vehicles[i].id, s.vehicles[i].body_radius_m,
                          s.vehicles[i].role == VehicleRole::leader});
      json statics = scene_world(t, scene, bodies, world_id);
      for (json& e : statics["entities"]) update["entities"].push_back(std::move(e));
      // The worlds changed: what the previous ones drew goes (deletions apply before entities).
      if (first_world)
        update["deletions"].push_back({{"timestamp", stamp(t)}, {"type", 1}, {"id", ""}});
    }
    first_world = false;
    put(every, std::string{kSceneTopic}, update);
  }
  if (with_grid && s.grid && s.grid->width > 0) {
    const GridSnapshot& g = *s.grid;
    const GridView view{.resolution_m = g.resolution_m,
                        .origin_x_m = g.origin_x_m,
                        .origin_y_m = g.origin_y_m,
                        .width = g.width,
                        .height = g.height,
                        .cells = {reinterpret_cast<const char*>(g.cells.data()), g.cells.size()}};
    put(every, std::string{kGridTopic}, grid(t, view));
  }
  return out;
}

std::vector<LiveMessage> event_messages(const std::vector<LiveEvent>& events,
                                        const LiveCatalog& catalog) {
  std::vector<LiveMessage> out;
  const auto id = catalog.id_of(std::string{kEveryWorld}, std::string{kEventsTopic});
  if (!id) return out;
  for (const LiveEvent& e : events) {
    const std::uint64_t t = unix_ms_to_ns(e.wall_ms);
    json line = log_line(t, e.kind, e.vehicle_id, e.other, e.detail);
    line["name"] = e.run_id.empty() ? "agv-station" : e.run_id;
    out.push_back({*id, t, shared(line)});
  }
  return out;
}

// --- frames ----------------------------------------------------------------------------------

std::string server_info_json(std::string_view name, std::string_view session_id) {
  return json{{"op", "serverInfo"},
              {"name", name},
              {"capabilities", json::array()},
              {"supportedEncodings", json::array()},
              {"metadata", json::object()},
              {"sessionId", session_id}}
      .dump();
}

std::string advertise_json(const std::vector<LiveChannel>& channels) {
  json list = json::array();
  for (const LiveChannel& c : channels) {
    const SchemaText& s = schema(c.schema);
    list.push_back({{"id", c.id},
                    {"topic", c.topic},
                    {"encoding", "json"},
                    {"schemaName", s.name},
                    {"schema", s.json_schema},
                    {"schemaEncoding", "jsonschema"}});
  }
  return json{{"op", "advertise"}, {"channels", std::move(list)}}.dump();
}

std::string unadvertise_json(const std::vector<std::uint32_t>& ids) {
  return json{{"op", "unadvertise"}, {"channelIds", ids}}.dump();
}

}  // namespace agv::foxglove
