// Slot assignment cost (control/formation.cpp): the Hungarian matching of N followers to the
// triangle's slots from a square start grid at 2 m pitch, as in hundred_vehicles.json. Runs once
// per run, at the start.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "control/formation.hpp"

namespace {

void BM_OptimalSlotAssignment(benchmark::State& state) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const auto slots = agv::formation_slots(agv::FormationShape::triangle, n, 1.5);
  const auto cols = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n + 1))));
  std::vector<agv::Vec2> start;
  for (std::size_t i = 1; i <= n; ++i)  // index 0 of the grid is the leader
    start.push_back({-2.0 * static_cast<double>(i / cols), 2.0 * static_cast<double>(i % cols)});
  const agv::Pose2 leader{0.0, 0.0, 0.0};
  for (auto _ : state) {
    auto got = agv::optimal_slot_assignment(slots, leader, start);
    benchmark::DoNotOptimize(got.data());
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_OptimalSlotAssignment)
    ->Arg(9)
    ->Arg(99)
    ->Arg(299)
    ->Arg(999)
    ->Unit(benchmark::kMicrosecond)
    ->Complexity();

}  // namespace
