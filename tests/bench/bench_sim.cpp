// Whole-simulator cost: the paper scenario at full fidelity, and step cost versus fleet size.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <string>
#include <vector>

#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"

namespace agv {
namespace {

// Paper scenario end to end; reports the real-time factor (simulated s per wall s).
void BM_SimPaperScenario(benchmark::State& state) {
  Result<StationScenario> l = load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  if (!l) {
    state.SkipWithError("paper.json did not load");
    return;
  }
  double sim_s = 0.0;
  for (auto _ : state) {
    Simulator sim(*l);
    while (!sim.finished()) sim.step();
    sim_s += sim.time();
    benchmark::DoNotOptimize(sim.state_hash());
  }
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(sim_s, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimPaperScenario)->Unit(benchmark::kMillisecond)->UseRealTime();

// N vehicles in a line-abreast formation crossing a field of obstacles; measures one step (with
// the lidar's share amortised: the lidar runs every other step at the defaults).
Scenario fleet(int n) {
  Scenario s;
  s.name = "fleet" + std::to_string(n);
  const int cols = static_cast<int>(std::ceil(std::sqrt(n)));
  const double span = 1.6 * cols;
  s.world.bounds = {-span - 10, -span - 10, span + 60, span + 10};
  for (int k = 0; k < n; ++k) {
    const double x = -1.6 * (k / cols), y = 1.6 * (k % cols) - 0.8 * cols;
    s.vehicles.push_back({"v" + std::to_string(k), {x, y, 0.0}, 0.15});
  }
  for (int k = 0; k < 20; ++k)
    s.world.obstacles.push_back({"o" + std::to_string(k),
                                 Circle{{6.0 + 2.5 * (k % 10), -span / 2 + span * (k / 10)}, 0.4}});
  s.mission.leader = "v0";
  for (int k = 1; k < n; ++k) s.mission.followers.push_back("v" + std::to_string(k));
  s.mission.formation.shape = FormationShape::line_abreast;
  s.mission.waypoints = {{50, 0}};
  s.params.sim.duration_s = 1e4;
  return s;
}

// The large-fleet layout of sim/scenarios/make_fleet.py (ten_thousand_vehicles.json): N AGVs on
// a square grid at 1.3 m pitch, the leader at the front, forming a triangle at 1.1 m spacing
// (slots by optimal assignment) on the way to a goal 60 m ahead; bounds as tight as the script's,
// so that 10,000 vehicles fit the grid's 2^24 cells.
Scenario triangle_fleet(int n) {
  Scenario s;
  s.name = "triangle" + std::to_string(n);
  const int cols = static_cast<int>(std::ceil(std::sqrt(n)));
  std::vector<Vec2> at;
  for (int k = 0; k < n; ++k) at.push_back({-1.3 * (k / cols), 1.3 * (k % cols - cols / 2)});
  std::rotate(at.begin(), at.begin() + cols / 2, at.begin() + cols / 2 + 1);  // leader first
  int rows = 0;
  for (int placed = 0; placed < n - 1; placed += rows + 1) ++rows;
  double half_width = 0.55 * rows, back = 60.0 - 1.1 * rows * std::sqrt(3.0) / 2.0;
  for (const Vec2& p : at) {
    half_width = std::max(half_width, std::abs(p.y));
    back = std::min(back, p.x);
  }
  s.world.bounds = {back - 8.0, -half_width - 8.0, 68.0, half_width + 8.0};
  for (int k = 0; k < n; ++k)
    s.vehicles.push_back({"v" + std::to_string(k), {at[k].x, at[k].y, 0.0}, 0.15});
  s.world.obstacles.push_back({"o1", Circle{{30.0, half_width + 4.0}, 1.0}});
  s.world.obstacles.push_back({"o2", Circle{{45.0, -half_width - 4.0}, 1.0}});
  s.mission.leader = "v0";
  for (int k = 1; k < n; ++k) s.mission.followers.push_back("v" + std::to_string(k));
  s.mission.formation.shape = FormationShape::triangle;
  s.mission.formation.spacing_m = 1.1;
  s.mission.formation.assignment = SlotAssignment::optimal;
  s.mission.waypoints = {{60, 0}};
  s.params.sim.duration_s = 1e4;
  return s;
}

// One step of a triangle fleet of N (arg 0) with T threads (arg 1): wall time per step, the
// real-time factor and the cost per vehicle-step; CPU time is the calling thread's only (Google
// Benchmark's), so the process CPU is reported as a counter too.
void BM_SimStepFleet(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Simulator sim(triangle_fleet(n), static_cast<unsigned>(state.range(1)));
  for (int k = 0; k < 20; ++k) sim.step();  // warm up: first scans, grid allocated
  const std::clock_t c0 = std::clock();
  for (auto _ : state) sim.step();
  const double cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  const double dt = sim.scenario().params.sim.control_period_s;
  state.counters["vehicles"] = n;
  state.counters["rtf"] = benchmark::Counter(dt, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["us_per_vehicle"] = benchmark::Counter(
      n * 1e-6, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["process_cpu_ms_per_step"] = 1e3 * cpu_s / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SimStepFleet)
    ->ArgsProduct({{100, 1000, 10000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The line-abreast fleet of the older table (docs/benchmarks.md), one thread.
void BM_SimStepLineFleet(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Simulator sim(fleet(n));
  for (int k = 0; k < 20; ++k) sim.step();
  for (auto _ : state) sim.step();
  const double dt = sim.scenario().params.sim.control_period_s;
  state.counters["rtf"] = benchmark::Counter(dt, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["us_per_vehicle"] = benchmark::Counter(
      n * 1e-6, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_SimStepLineFleet)
    ->Arg(3)
    ->Arg(10)
    ->Arg(30)
    ->Arg(100)
    ->Arg(300)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();

/// The spread of single step costs (what a real-time loop and its stream feel): 400 steps of the
/// fleet timed one by one; counters p50/p90/p99/max in ms (400 steps = 20 s: four OctoMap syncs,
/// i.e. the top 1 %). Arg 1 = staggered lidars (the default),
/// 0 = every lidar on the same step.
void BM_SimStepSpread(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Scenario sc = fleet(n);
  sc.params.lidar.stagger = state.range(1) != 0;
  std::vector<double> ms;
  for (auto _ : state) {
    state.PauseTiming();
    Simulator sim(sc);
    for (int k = 0; k < 20; ++k) sim.step();
    ms.clear();
    state.ResumeTiming();
    for (int k = 0; k < 400; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      sim.step();
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  std::sort(ms.begin(), ms.end());
  state.counters["step_p50_ms"] = ms[ms.size() / 2];
  state.counters["step_p90_ms"] = ms[ms.size() * 90 / 100];
  state.counters["step_p99_ms"] = ms[ms.size() * 99 / 100];
  state.counters["step_max_ms"] = ms.back();
}
BENCHMARK(BM_SimStepSpread)
    ->Args({100, 1})
    ->Args({100, 0})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace agv
