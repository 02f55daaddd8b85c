#pragma once
// Random point clouds for the tests that compare a spatial index with brute force. Test-only.
#include <cstddef>
#include <random>
#include <vector>

#include "control/geometry.hpp"

namespace agv::test {

/// `n` points, both coordinates drawn from `u` with `rng` (x before y, point after point), so
/// that a seed gives the same cloud everywhere.
inline std::vector<Vec2> random_points(std::size_t n, std::mt19937_64& rng,
                                       std::uniform_real_distribution<double>& u) {
  std::vector<Vec2> points(n);
  for (Vec2& q : points) q = {u(rng), u(rng)};
  return points;
}

}  // namespace agv::test
