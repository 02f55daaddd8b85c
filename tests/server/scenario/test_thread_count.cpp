// A run is the same bit for bit whatever the number of threads its steps use
// (sim/parallel_step.cpp, docs/algorithms.md "Parallel stepping").
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "server/scenario/scenario_loader.hpp"
#include "server/telemetry/run_summary.hpp"
#include "sim/simulator.hpp"

namespace agv {
namespace {

Scenario load(const std::string& name) {
  Result<StationScenario> l =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/" + name + ".json");
  EXPECT_TRUE(l.ok()) << format_problems(issues_of(l));
  return l.ok() ? Scenario(*l) : Scenario{};
}

/// What a run leaves: the hash, every event in order, and the metrics that are not in the hash.
struct Outcome {
  std::uint64_t hash = 0;
  std::vector<std::string> events;
  int collisions = 0, no_free_direction = 0;
  double min_distance = 0.0, min_clearance = 0.0, rms = 0.0;
};

Outcome run(const Scenario& sc, unsigned threads) {
  Simulator sim(sc, threads);
  EXPECT_EQ(sim.threads(), threads);
  Outcome o;
  while (!sim.finished()) {
    sim.step();
    for (const SimEvent& e : sim.step_events())
      o.events.push_back(std::to_string(e.time_s) + " " + to_string(e.kind) + " " + e.vehicle +
                         " " + e.other + " " + e.detail);
  }
  const RunMetrics& m = sim.metrics();
  o.hash = m.state_hash;
  o.collisions = m.collisions;
  o.no_free_direction = m.no_free_direction_events;
  o.min_distance = m.min_inter_agv_distance_m;
  o.min_clearance = m.min_obstacle_clearance_m;
  o.rms = m.formation_rms_error_m;
  return o;
}

void expect_same(const Outcome& a, const Outcome& b, unsigned threads) {
  EXPECT_EQ(hash_hex(a.hash), hash_hex(b.hash)) << threads << " threads";
  EXPECT_EQ(a.events, b.events) << threads << " threads";
  EXPECT_EQ(a.collisions, b.collisions);
  EXPECT_EQ(a.no_free_direction, b.no_free_direction);
  EXPECT_EQ(a.min_distance, b.min_distance);
  EXPECT_EQ(a.min_clearance, b.min_clearance);
  EXPECT_EQ(a.rms, b.rms);
}

TEST(ThreadCount, PaperRunIsTheSameWithOneTwoAndFourThreads) {
  const Scenario sc = load("paper");
  const Outcome one = run(sc, 1);
  EXPECT_EQ(hash_hex(one.hash), "b9787bb486d1d6fd");  // tests/server/telemetry's paper hash
  EXPECT_FALSE(one.events.empty());
  for (unsigned t : {2u, 4u}) expect_same(one, run(sc, t), t);
}

TEST(ThreadCount, HundredVehiclesAreTheSameWithOneTwoAndFourThreads) {
  Scenario sc = load("hundred_vehicles");
  // Forming up (collisions avoided, mode changes, contacts searched): the busiest part.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  sc.params.sim.duration_s = 3.0;
#else
  sc.params.sim.duration_s = 20.0;
#endif
  const Outcome one = run(sc, 1);
  EXPECT_GT(one.events.size(), 10u) << "a run without events would test less";
  for (unsigned t : {2u, 4u}) expect_same(one, run(sc, t), t);
}

TEST(ThreadCount, EveryCoreByDefaultOfZero) {
  Scenario sc = load("paper");
  const Simulator sim(sc, 0);
  EXPECT_GE(sim.threads(), 1u);
  EXPECT_EQ(sim.threads(), std::max(1u, std::thread::hardware_concurrency()));
}

TEST(TenThousandVehicles, FitsTheGridAndSteps) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "Release only: the 10,000-vehicle start takes minutes under sanitizers";
#endif
  Scenario sc = load("ten_thousand_vehicles");
  ASSERT_EQ(sc.vehicles.size(), 10000u);
  sc.params.sim.duration_s = 0.1;
  Simulator sim(std::move(sc), 2);  // throws if the grid would exceed OccupancyGrid::kMaxCells
  EXPECT_LE(static_cast<long>(sim.grid().width()) * sim.grid().height(), OccupancyGrid::kMaxCells);
  while (!sim.finished()) sim.step();
  EXPECT_EQ(sim.metrics().steps, 2u);
  EXPECT_EQ(sim.metrics().collisions, 0);
}

}  // namespace
}  // namespace agv
