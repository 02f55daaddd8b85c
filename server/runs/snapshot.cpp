#include "server/runs/snapshot.hpp"

#include <algorithm>

#include "server/core/base64.hpp"
#include "server/scenario/zone_json.hpp"

namespace agv {

using json = nlohmann::json;

std::shared_ptr<GridSnapshot> quantise_grid(const OccupancyGrid& grid, const std::string& run_id) {
  return quantise_grid(grid.view(), grid.revision(), run_id);
}

std::shared_ptr<GridSnapshot> quantise_grid(const GridView& v, std::uint64_t revision,
                                            const std::string& run_id) {
  auto g = std::make_shared<GridSnapshot>();
  g->revision = revision;
  g->run_id = run_id;
  g->resolution_m = v.resolution_m;
  g->origin_x_m = v.origin_x_m;
  g->origin_y_m = v.origin_y_m;
  g->width = v.width;
  g->height = v.height;
  const std::size_t n = static_cast<std::size_t>(v.width) * static_cast<std::size_t>(v.height);
  g->cells.resize(n);
  // floor(c × 255 + 0.5) in double is lround(c × 255) for c in [0, 1] (c × 255 is exact in
  // double), without a libm call per cell: the loop vectorises (10 M cells in the 100-vehicle
  // world; lroundf was a quarter of the server's CPU there).
  for (std::size_t i = 0; i < n && v.certainty != nullptr; ++i) {
    const double c = std::clamp(static_cast<double>(v.certainty[i]), 0.0, 1.0);
    // Half up, as the dashboard and the stored grids have always been quantised.
    g->cells[i] =
        static_cast<std::uint8_t>(c * 255.0 + 0.5);  // NOLINT(bugprone-incorrect-roundings)
  }
  return g;
}

std::string rle_base64(const std::vector<std::uint8_t>& cells) {
  std::string raw;
  for (std::size_t i = 0; i < cells.size();) {
    std::size_t j = i + 1;
    while (j < cells.size() && j - i < 256 && cells[j] == cells[i]) ++j;
    raw.push_back(static_cast<char>(j - i - 1));
    raw.push_back(static_cast<char>(cells[i]));
    i = j;
  }
  return base64_encode(raw);
}

std::optional<std::vector<std::uint8_t>> rle_base64_decode(const std::string& text) {
  const std::optional<std::string> decoded = base64_decode(text);
  if (!decoded) return std::nullopt;
  const std::string& raw = *decoded;
  if (raw.size() % 2 != 0) return std::nullopt;
  std::vector<std::uint8_t> cells;
  for (std::size_t i = 0; i < raw.size(); i += 2)
    cells.insert(cells.end(), static_cast<std::size_t>(static_cast<unsigned char>(raw[i])) + 1,
                 static_cast<std::uint8_t>(raw[i + 1]));
  return cells;
}

json grid_json(const GridSnapshot& g) {
  return {{"run_id", g.run_id.empty() ? json() : json(g.run_id)},
          {"revision", g.revision},
          {"resolution_m", g.resolution_m},
          {"origin", {{"x_m", g.origin_x_m}, {"y_m", g.origin_y_m}}},
          {"size", {{"width", g.width}, {"height", g.height}}},
          {"encoding", "u8-rle-base64"},
          {"encoding_note",
           "base64 of (count-1, value) byte pairs; row-major from the lower-left cell; "
           "certainty = value / 255"},
          {"cells", rle_base64(g.cells)}};
}

json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms, const std::string& run_id) {
  return vehicle_json(v, last_seen_ms, run_id, nullptr);
}

json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms, const std::string& run_id,
                  const ExternalVehicleStatus* ext) {
  json j;
  j["id"] = v.id;
  j["role"] = to_string(v.role);
  j["source"] = to_string(ext ? ext->source : v.source);
  j["pose"] = {{"x_m", v.pose.x}, {"y_m", v.pose.y}, {"theta_rad", v.pose.theta}};
  j["velocity"] = {{"v_mps", v.command.v_mps}, {"omega_radps", v.command.omega_radps}};
  if (ext == nullptr) {
    j["link"] = {{"state", "ok"}, {"kind", "simulated"}};
    j["last_seen_ms"] = last_seen_ms;
    j["endpoint"] = nullptr;
    j["engagement"] = nullptr;
    j["detail"] = nullptr;
  } else {
    j["link"] = {{"state", to_string(ext->link)}, {"kind", to_string(ext->source)}};
    j["last_seen_ms"] = ext->last_seen_wall_ms > 0 ? json(ext->last_seen_wall_ms) : json();
    j["endpoint"] = ext->endpoint.empty() ? json() : json(ext->endpoint);
    j["engagement"] = to_string(ext->engagement);
    j["detail"] = ext->detail.empty() ? json() : json(ext->detail);
    j["commands_sent"] = ext->commands_sent;
    if (ext->source == VehicleSource::mavlink) j["system_id"] = ext->system_id;
    if (ext->source == VehicleSource::json) j["body"] = ext->body;
    if (ext->pose) {
      const ExternalPose& p = *ext->pose;
      // Idle: the scenario's pose is only a placeholder, so show where the vehicle really is.
      if (run_id.empty())
        j["pose"] = {{"x_m", p.pose.x}, {"y_m", p.pose.y}, {"theta_rad", p.pose.theta}};
      j["measured"] = {
          {"pose", {{"x_m", p.pose.x}, {"y_m", p.pose.y}, {"theta_rad", p.pose.theta}}},
          {"velocity", p.has_velocity ? json{{"v_mps", p.velocity.v_mps},
                                             {"omega_radps", p.velocity.omega_radps}}
                                      : json()},
          {"seq", p.seq}};
    } else {
      j["measured"] = nullptr;
    }
  }
  j["mode"] = to_string(v.mode);
  j["formation_error_m"] = v.formation_error_m;
  j["run_id"] = run_id.empty() ? json() : json(run_id);
  return j;
}

VfhSnapshot vfh_snapshot(const Simulator& sim, std::size_t i) {
  const VfhResult& v = sim.vfh(i);
  VfhSnapshot out;
  out.vehicle_id = sim.vehicles()[i].id;
  out.steering_rad = v.steering_rad;
  out.target_rad = sim.vehicles()[i].vfh_target_rad;
  out.polar = v.polar;
  out.binary = v.binary;
  out.masked = v.masked;
  const std::vector<double>& r = sim.scan(i).ranges;
  out.scan_ranges.assign(r.begin(), r.end());
  // Beam k of n at −π + 2πk/n (Lidar::Lidar).
  out.scan_angle_min_rad = -kPi;
  out.scan_angle_step_rad = r.empty() ? 0.0 : 2.0 * kPi / static_cast<double>(r.size());
  out.scan_range_max_m = sim.scenario().params.lidar.range_max_m;
  return out;
}

const RunView* Snapshot::run_of_vehicle(std::size_t i) const {
  for (const RunView& r : runs)
    if (i >= r.first_vehicle && i < r.first_vehicle + r.vehicle_count) return &r;
  return nullptr;
}

json snapshot_vehicles_json(const Snapshot& s) {
  json v = json::array();
  static const std::string none;
  for (std::size_t i = 0; i < s.vehicles.size(); ++i) {
    const VehicleState& x = s.vehicles[i];
    const ExternalVehicleStatus* ext = nullptr;
    for (const auto& e : s.external)
      if (e.id == x.id) ext = &e;
    const RunView* r = s.run_of_vehicle(i);
    v.push_back(vehicle_json(x, s.wall_ms, r ? r->run_id : none, ext));
  }
  return v;
}

json runs_json(const Snapshot& s) {
  json out = json::array();
  for (const RunView& r : s.runs) {
    json ids = json::array();
    for (std::size_t i = r.first_vehicle;
         i < r.first_vehicle + r.vehicle_count && i < s.vehicles.size(); ++i)
      ids.push_back(s.vehicles[i].id);
    out.push_back({{"run_id", r.run_id.empty() ? json() : json(r.run_id)},
                   {"status", r.status},
                   {"scenario", r.scenario},
                   {"sim_time_s", r.sim_time_s},
                   {"paused", r.paused},
                   {"vehicle_ids", std::move(ids)},
                   {"zones", r.zones ? zones_to_json(*r.zones) : json::array()}});
  }
  return out;
}

}  // namespace agv
