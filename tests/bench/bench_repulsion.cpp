// Eq. (12) cost versus fleet size: the hash grid (compute_repulsion) against the plain double
// loop. Vehicles stand on a square grid like a formation; at 1.5 m spacing (the default formation
// spacing, > r_out) nobody interacts, at 0.6 m everyone has 4–8 neighbours.
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "control/repulsion.hpp"

namespace {

std::vector<agv::Vec2> grid_positions(std::size_t n, double spacing_m) {
  const auto cols = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n))));
  std::vector<agv::Vec2> pos;
  pos.reserve(n);
  for (std::size_t i = 0; i < n; ++i)
    pos.push_back(
        {static_cast<double>(i % cols) * spacing_m, static_cast<double>(i / cols) * spacing_m});
  return pos;
}

void run_grid(benchmark::State& state, double spacing_m) {
  const auto pos = grid_positions(static_cast<std::size_t>(state.range(0)), spacing_m);
  const agv::RepulsionParams p;
  agv::RepulsionResult r;
  for (auto _ : state) {
    agv::compute_repulsion(pos, p, r);
    benchmark::DoNotOptimize(r.force.data());
    benchmark::ClobberMemory();
  }
  state.SetComplexityN(state.range(0));
  state.counters["vehicles_per_s"] = benchmark::Counter(
      static_cast<double>(state.range(0)) * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate);
}

void RepulsionScaling(benchmark::State& state) { run_grid(state, 1.5); }
void RepulsionScalingDense(benchmark::State& state) { run_grid(state, 0.6); }

// The O(N²) reference: every pair, no grid.
void RepulsionBruteForceDense(benchmark::State& state) {
  const auto pos = grid_positions(static_cast<std::size_t>(state.range(0)), 0.6);
  const agv::RepulsionParams p;
  std::vector<agv::Vec2> force(pos.size());
  for (auto _ : state) {
    for (std::size_t i = 0; i < pos.size(); ++i) {
      agv::Vec2 f{};
      for (std::size_t j = 0; j < pos.size(); ++j) {
        if (j == i) continue;
        const agv::Vec2 diff = pos[i] - pos[j];
        const double d = std::hypot(diff.x, diff.y);
        if (!(d <= p.r_out_m)) continue;
        f += agv::repulsion_magnitude(d, p) * agv::Vec2{diff.x / d, diff.y / d};
      }
      force[i] = f;
    }
    benchmark::DoNotOptimize(force.data());
    benchmark::ClobberMemory();
  }
  state.SetComplexityN(state.range(0));
}

/// The fleet sizes every repulsion benchmark runs at.
void fleet_sizes(benchmark::internal::Benchmark* b) {
  for (int n : {3, 10, 30, 100, 300, 1000}) b->Arg(n);
}

}  // namespace

BENCHMARK(RepulsionScaling)->Apply(fleet_sizes)->Complexity();
BENCHMARK(RepulsionScalingDense)->Apply(fleet_sizes)->Complexity();
BENCHMARK(RepulsionBruteForceDense)->Apply(fleet_sizes)->Complexity();
