// Slot assignment cost (control/formation.cpp, control/assignment.cpp): N followers matched to
// the triangle's slots from a square start grid at 2 m pitch, as in hundred_vehicles.json. Runs
// once per run, at the start. Up to kExactAssignmentMaxFollowers the Hungarian method, above it
// the auction (BM_OptimalSlotAssignment follows that switch; BM_HungarianSlotAssignment is the
// exact method at any N, for comparison).
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "control/formation.hpp"

namespace {

struct Fleet {
  std::vector<agv::Vec2> slots, start;
};

Fleet grid_fleet(std::size_t n) {
  Fleet f;
  f.slots = agv::formation_slots(agv::FormationShape::triangle, n, 1.5);
  const auto cols = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n + 1))));
  for (std::size_t i = 1; i <= n; ++i)  // index 0 of the grid is the leader
    f.start.push_back({-2.0 * static_cast<double>(i / cols), 2.0 * static_cast<double>(i % cols)});
  return f;
}

void BM_OptimalSlotAssignment(benchmark::State& state) {
  const Fleet f = grid_fleet(static_cast<std::size_t>(state.range(0)));
  const agv::Pose2 leader{0.0, 0.0, 0.0};
  for (auto _ : state) {
    auto got = agv::optimal_slot_assignment(f.slots, leader, f.start);
    benchmark::DoNotOptimize(got.data());
  }
}
BENCHMARK(BM_OptimalSlotAssignment)
    ->Arg(9)
    ->Arg(99)
    ->Arg(299)
    ->Arg(999)
    ->Arg(9999)
    ->Unit(benchmark::kMillisecond);

void BM_HungarianSlotAssignment(benchmark::State& state) {
  const Fleet f = grid_fleet(static_cast<std::size_t>(state.range(0)));
  std::vector<std::vector<double>> cost(f.slots.size(), std::vector<double>(f.slots.size()));
  for (std::size_t k = 0; k < f.start.size(); ++k)
    for (std::size_t m = 0; m < f.slots.size(); ++m)
      cost[k][m] = agv::squared_norm(f.start[k] - f.slots[m]);
  for (auto _ : state) {
    auto got = agv::min_cost_assignment(cost);
    benchmark::DoNotOptimize(got.data());
  }
}
BENCHMARK(BM_HungarianSlotAssignment)->Arg(299)->Arg(999)->Unit(benchmark::kMillisecond);

}  // namespace
