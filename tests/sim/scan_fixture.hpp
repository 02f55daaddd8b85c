#pragma once
// Lidar scans for the occupancy grid's tests and benchmarks (tests/sim/test_occupancy_grid.cpp,
// tests/bench/bench_grid.cpp): a scan as plain vectors, and the scan of an empty rectangular
// room computed in closed form.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "control/geometry.hpp"
#include "sim/occupancy_grid.hpp"

namespace agv {

struct TestScan {
  Vec2 origin{};
  double heading = 0.0;
  std::vector<double> ranges, angles;  ///< NaN = no return
  std::vector<std::uint8_t> skip;
  double max_range = 4.0;
  ScanInsert insert() const {
    ScanInsert s;
    s.origin = origin;
    s.heading_rad = heading;
    s.ranges = ranges;
    s.angles = angles;
    s.skip = skip;
    s.max_range_m = max_range;
    return s;
  }
  int returns() const {
    return static_cast<int>(
        std::count_if(ranges.begin(), ranges.end(), [](double r) { return !std::isnan(r); }));
  }
};

/// A `beams`-beam scan (angles −π + i·2π/beams, robot frame) of the walls of the axis-aligned
/// room [x0, x1] × [y0, y1] from `o` inside it; beams longer than max_range come back as NaN
/// (no return), like a real lidar.
inline TestScan room_scan(Vec2 o, double heading, double x0, double y0, double x1, double y1,
                          double max_range = 4.0, int beams = 360) {
  TestScan s;
  s.origin = o;
  s.heading = heading;
  s.max_range = max_range;
  for (int i = 0; i < beams; ++i) {
    const double a = -kPi + i * (2.0 * kPi / beams);
    const double th = heading + a;
    const double c = std::cos(th), sn = std::sin(th);
    double t = std::numeric_limits<double>::infinity();
    if (c > 0) t = std::min(t, (x1 - o.x) / c);
    if (c < 0) t = std::min(t, (x0 - o.x) / c);
    if (sn > 0) t = std::min(t, (y1 - o.y) / sn);
    if (sn < 0) t = std::min(t, (y0 - o.y) / sn);
    s.angles.push_back(a);
    s.ranges.push_back(t <= max_range ? t : std::numeric_limits<double>::quiet_NaN());
  }
  return s;
}

}  // namespace agv
