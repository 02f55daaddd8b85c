// Dead-reckoning over the link latency (control/latency.hpp).
#include "control/latency.hpp"

#include <algorithm>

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

}  // namespace agv
