#pragma once
// `agv-station simulate`: run a scenario headless as fast as possible, CSV out, JSON summary.
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "sim/simulator.hpp"

namespace agv {

struct SimulateOptions {
  std::string scenario_path;
  std::string csv_path;                  ///< empty = no CSV
  std::optional<std::uint64_t> seed;     ///< overrides the scenario's seed
  std::optional<double> duration_s;      ///< overrides params.sim.duration_s
  std::optional<double> noise_stddev_m;  ///< overrides params.lidar.noise_stddev_m
  bool progress = false;                 ///< progress line on stderr (a terminal)
  unsigned threads = 0;                  ///< threads a step uses; 0 = every core
};

/// Returns the process exit code: 0 run completed, 2 bad scenario/options, 1 I/O failure.
int run_simulate(const SimulateOptions& opt, std::ostream& out, std::ostream& err);

}  // namespace agv
