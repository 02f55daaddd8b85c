// VFH+ step() cost per call for each variant. Goal: matlab variant, 360 readings × 360 sectors,
// ≤ 3 µs per call on one core; figures and load in docs/benchmarks.md ("VFH+ step per call").
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "control/vfh.hpp"

namespace {

using agv::kPi;

// A 360° scan of a 6 m × 4 m room seen from (1, 0.5) off its centre, with a 0.4 m box 1.2 m
// ahead: every reading in range, obstacles near and far, like a cluttered indoor scene.
struct Scene {
  std::vector<double> ranges, angles;
  std::vector<float> grid;
  agv::GridView view;
  explicit Scene(int readings) {
    for (int j = 0; j < readings; ++j) {
      const double t = -kPi + (j + 0.5) * 2.0 * kPi / readings;
      const double c = std::cos(t), s = std::sin(t);
      // Walls x = ±3, y = ±2 around the room centre; vehicle at (1, 0.5).
      double r = 1e9;
      if (c > 1e-12) r = std::min(r, (3.0 - 1.0) / c);
      if (c < -1e-12) r = std::min(r, (-3.0 - 1.0) / c);
      if (s > 1e-12) r = std::min(r, (2.0 - 0.5) / s);
      if (s < -1e-12) r = std::min(r, (-2.0 - 0.5) / s);
      if (std::abs(t) < 0.16) r = std::min(r, 1.2 / c);  // the box face
      ranges.push_back(r > 3.9 ? std::nan("") : r);
      angles.push_back(t);
    }
    // A 200 × 200 grid at 0.05 m (10 m × 10 m) around the vehicle with the same box and walls.
    const int w = 200;
    grid.assign(static_cast<std::size_t>(w * w), 0.0f);
    view.resolution_m = 0.05;
    view.origin_x_m = -4.0;
    view.origin_y_m = -4.5;
    view.width = w;
    view.height = w;
    for (int iy = 0; iy < w; ++iy) {
      for (int ix = 0; ix < w; ++ix) {
        const double x = view.origin_x_m + (ix + 0.5) * 0.05;
        const double y = view.origin_y_m + (iy + 0.5) * 0.05;
        const bool wall = (std::abs(std::abs(x) - 3.0) < 0.05 && std::abs(y) <= 2.0) ||
                          (std::abs(std::abs(y) - 2.0) < 0.05 && std::abs(x) <= 3.0);
        const bool box = x > 2.2 && x < 2.3 && std::abs(y - 0.5) < 0.2;
        if (wall || box) grid[static_cast<std::size_t>(iy * w + ix)] = 0.9f;
      }
    }
    view.certainty = grid.data();
  }
};

void run(benchmark::State& state, agv::VfhVariant variant) {
  const int sectors = static_cast<int>(state.range(0));
  const int readings = static_cast<int>(state.range(1));
  Scene scene(readings);
  agv::VfhParams p;
  p.variant = variant;
  p.sectors = sectors;
  agv::Vfh vfh(p);
  agv::VfhInput in;
  in.ranges = scene.ranges;
  in.angles = scene.angles;
  in.target_rad = 0.3;
  in.pose = {1.0, 0.5, 0.0};
  in.grid = scene.view;
  agv::VfhResult out;
  vfh.step(in, out);  // first call sizes the buffers
  for (auto _ : state) {
    vfh.step(in, out);
    benchmark::DoNotOptimize(out.steering_rad);
    benchmark::ClobberMemory();
  }
}

void BM_VfhMatlab(benchmark::State& s) { run(s, agv::VfhVariant::matlab); }
void BM_VfhPaper(benchmark::State& s) { run(s, agv::VfhVariant::paper); }
void BM_VfhClassic(benchmark::State& s) { run(s, agv::VfhVariant::classic); }

}  // namespace

BENCHMARK(BM_VfhMatlab)
    ->Args({360, 360})
    ->Args({180, 360})
    ->Args({180, 180})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VfhPaper)->Args({360, 360})->Args({180, 360})->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VfhClassic)->Args({360, 360})->Args({180, 360})->Unit(benchmark::kMicrosecond);
