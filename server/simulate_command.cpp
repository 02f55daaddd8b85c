#include "server/simulate_command.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "server/scenario_loader.hpp"
#include "server/telemetry_csv.hpp"

namespace agv {

std::string hash_hex(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
}  // namespace

nlohmann::json summary_json(const Simulator& sim, double wall_time_s) {
  const RunMetrics& m = sim.metrics();
  nlohmann::json j;
  j["scenario"] = sim.scenario().name;
  j["seed"] = sim.scenario().seed;
  j["vehicles"] = sim.vehicles().size();
  j["goal_reached"] = m.goal_reached;
  j["collisions"] = m.collisions;
  j["min_inter_agv_distance_m"] = finite_or_null(m.min_inter_agv_distance_m);
  j["min_obstacle_clearance_m"] = finite_or_null(m.min_obstacle_clearance_m);
  j["formation_rms_error_m"] = m.formation_rms_error_m;
  j["final_formation_error_m"] = m.final_formation_error_m;
  j["no_free_direction_events"] = m.no_free_direction_events;
  j["steps"] = m.steps;
  j["sim_time_s"] = m.sim_time_s;
  j["wall_time_s"] = wall_time_s;
  j["real_time_factor"] = wall_time_s > 0.0 ? m.sim_time_s / wall_time_s : 0.0;
  j["state_hash"] = hash_hex(m.state_hash);
  return j;
}

int run_simulate(const SimulateOptions& opt, std::ostream& out, std::ostream& err) {
  ScenarioLoad load = load_scenario_file(opt.scenario_path);
  if (!load.scenario) {
    err << "agv-station simulate: " << opt.scenario_path << " is not a valid scenario:\n"
        << format_problems(load.problems);
    return 2;
  }
  Scenario sc = std::move(*load.scenario);
  if (opt.seed) sc.seed = *opt.seed;
  if (opt.duration_s) sc.params.sim.duration_s = *opt.duration_s;
  if (opt.noise_stddev_m) sc.params.lidar.noise_stddev_m = *opt.noise_stddev_m;
  if (auto problems = sc.params.validate(); !problems.empty()) {
    err << "agv-station simulate: invalid option:\n";
    for (const auto& p : problems) err << "  " << p << "\n";
    return 2;
  }

  std::ofstream csv;
  if (!opt.csv_path.empty()) {
    csv.open(opt.csv_path, std::ios::binary | std::ios::trunc);
    if (!csv) {
      err << "agv-station simulate: cannot write " << opt.csv_path << "\n";
      return 1;
    }
    write_telemetry_csv_header(csv);
  }

  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto last_progress = t0;
  Simulator sim(std::move(sc));
  if (csv.is_open()) write_telemetry_csv_rows(csv, sim);
  const double duration = sim.scenario().params.sim.duration_s;
  while (!sim.finished()) {
    sim.step();
    if (csv.is_open()) write_telemetry_csv_rows(csv, sim);
    if (opt.progress && (sim.steps() & 63) == 0) {
      const auto now = clock::now();
      if (now - last_progress > std::chrono::milliseconds(200)) {
        last_progress = now;
        const double wall = std::chrono::duration<double>(now - t0).count();
        char line[160];
        std::snprintf(line, sizeof line, "\r  t = %7.2f s / %.0f s   %3.0f%%   RTF %6.0f   collisions %d ",
                      sim.time(), duration, 100.0 * sim.time() / duration,
                      wall > 0 ? sim.time() / wall : 0.0, sim.metrics().collisions);
        err << line << std::flush;
      }
    }
  }
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  if (opt.progress) err << "\r" << std::string(78, ' ') << "\r" << std::flush;
  if (csv.is_open()) {
    csv.flush();
    if (!csv) {
      err << "agv-station simulate: writing " << opt.csv_path << " failed\n";
      return 1;
    }
  }
  out << summary_json(sim, wall).dump() << std::endl;
  return 0;
}

}  // namespace agv
