// Dead-reckoning over the link latency (control/latency.hpp).
#include "control/latency.hpp"

#include <algorithm>
#include <cmath>

#include "control/kinematics.hpp"

namespace agv {

Twist acting_command(const DelayLine<Twist>& sent, double t, double command_latency_s,
                     const Twist& before) {
  const auto* it = sent.item_at(t - command_latency_s);
  return it != nullptr && it->time_s <= t - command_latency_s + kLatencyTimeSlack ? it->value
                                                                                  : before;
}

Pose2 predict_pose(const Pose2& pose, double pose_s, double act_s, const DelayLine<Twist>& sent,
                   double command_latency_s, const Twist& before) {
  const auto& items = sent.items();
  const std::size_t n = items.size();
  Pose2 p = pose;
  double t = pose_s;
  Twist acting = before;
  std::size_t next = 0;  // the first command not yet acting at t
  auto starts = [&](std::size_t k) { return items[k].time_s + command_latency_s; };
  while (next < n && starts(next) <= t + kLatencyTimeSlack) acting = items[next++].value;
  // Each pass integrates up to the next switch of command, or switches.
  while (t < act_s - kLatencyTimeSlack) {
    const double until = next < n ? std::min(act_s, starts(next)) : act_s;
    if (until > t) {
      p = integrate(p, acting, until - t);
      t = until;
    }
    while (next < n && starts(next) <= t + kLatencyTimeSlack) acting = items[next++].value;
  }
  return p;
}

void scan_in_frame(const Pose2& scan_pose, const Pose2& frame, std::span<const double> ranges,
                   std::span<const double> angles, FrameScan& out) {
  const std::size_t n = std::min(ranges.size(), angles.size());
  out.ranges.resize(n);
  out.angles.resize(n);
  const Vec2 offset = scan_pose.position() - frame.position();
  const double turn = scan_pose.theta - frame.theta;
  for (std::size_t k = 0; k < n; ++k) {
    const double a = scan_pose.theta + angles[k];
    if (std::isnan(ranges[k])) {
      out.ranges[k] = ranges[k];
      out.angles[k] = wrap_angle(angles[k] + turn);
      continue;
    }
    const Vec2 d = offset + ranges[k] * Vec2{std::cos(a), std::sin(a)};
    out.ranges[k] = norm(d);
    out.angles[k] = wrap_angle(std::atan2(d.y, d.x) - frame.theta);
  }
}

}  // namespace agv
