// agv-station simulate: a scenario file run headless, the telemetry CSV and the summary line.
#include "server/cli/simulate_command.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include "server/core/file_paths.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "server/telemetry/run_summary.hpp"
#include "server/telemetry/telemetry_csv.hpp"

namespace agv {

int run_simulate(const SimulateOptions& opt, std::ostream& out, std::ostream& err) {
  Result<StationScenario> load = load_scenario_file(opt.scenario_path);
  if (!load) {
    err << "agv-station simulate: " << opt.scenario_path << " is not a valid scenario:\n"
        << format_problems(load.problem().issues);
    return 2;
  }
  Scenario sc = std::move(load).value();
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
    if (const Status writable = check_output_file(opt.csv_path); !writable) {
      err << "agv-station simulate: --csv " << writable.problem().detail << "\n";
      return 2;
    }
    csv.open(opt.csv_path, std::ios::binary | std::ios::trunc);
    if (!csv) {
      err << "agv-station simulate: cannot write " << opt.csv_path << "\n";
      return 2;
    }
    write_telemetry_csv_header(csv);
  }

  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  auto last_progress = t0;
  // Validation judges a scenario as the Simulator does; should a rule be missed there, the
  // Simulator's own refusal still ends the command with a message, never an abort.
  std::unique_ptr<Simulator> made;
  try {
    made = std::make_unique<Simulator>(std::move(sc), opt.threads);
  } catch (const std::exception& e) {
    err << "agv-station simulate: cannot simulate " << opt.scenario_path << ": " << e.what()
        << "\n";
    return 2;
  }
  Simulator& sim = *made;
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
        std::snprintf(line, sizeof line,
                      "\r  t = %7.2f s / %.0f s   %3.0f%%   RTF %6.0f   collisions %d ", sim.time(),
                      duration, 100.0 * sim.time() / duration, wall > 0 ? sim.time() / wall : 0.0,
                      sim.metrics().collisions);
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
