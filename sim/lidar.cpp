#include "sim/lidar.hpp"

namespace agv {

Lidar::Lidar(const LidarParams& p) : p_(p) {
  const int n = p.beams;
  angles_.resize(static_cast<std::size_t>(n));
  cos_.resize(angles_.size());
  sin_.resize(angles_.size());
  for (int k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    angles_[i] = -kPi + 2.0 * kPi * k / n;
    cos_[i] = std::cos(angles_[i]);
    sin_[i] = std::sin(angles_[i]);
  }
}

}  // namespace agv
