#pragma once
// Link latency: a pose is measured some time before a decision, and the command decided acts
// some time after it. The decision uses the pose dead-reckoned (eq. 2) from the measured one to
// the instant the new command will act, with the commands already sent (docs/algorithms.md,
// "Latency"). Pure: no I/O.
#include <cstddef>
#include <deque>
#include <span>
#include <vector>

#include "control/geometry.hpp"

namespace agv {

/// Times of a latency series are compared with this slack, s, so that a time computed as
/// t − latency lands on the sample taken at it.
inline constexpr double kLatencyTimeSlack = 1e-9;

/// Values with the time they were taken; value_at(t) is the last one taken at or before t.
template <class T>
class DelayLine {
 public:
  struct Item {
    double time_s;
    T value;
  };
  /// Appends `value` taken at `time_s` (times non-decreasing); forgets what is older than
  /// `keep_s` before it, keeping the last value before that window.
  void push(double time_s, const T& value, double keep_s) {
    items_.push_back({time_s, value});
    while (items_.size() > 1 && items_[1].time_s <= time_s - keep_s - kLatencyTimeSlack)
      items_.pop_front();
  }
  /// The last value taken at or before t, the oldest when all are later; `fallback` when empty.
  T value_at(double t, const T& fallback) const {
    const Item* it = item_at(t);
    return it != nullptr ? it->value : fallback;
  }
  /// The last item taken at or before t, the oldest when all are later; null when empty.
  const Item* item_at(double t) const {
    if (items_.empty()) return nullptr;
    const Item* best = &items_.front();
    for (const Item& it : items_) {
      if (it.time_s > t + kLatencyTimeSlack) break;
      best = &it;
    }
    return best;
  }
  bool empty() const { return items_.empty(); }
  void clear() { items_.clear(); }

  /// Oldest first.
  const std::deque<Item>& items() const { return items_; }

 private:
  std::deque<Item> items_;
};

/// The command acting at `t` when each command of `sent` acts `command_latency_s` after it was
/// sent: the last sent at or before t − command_latency_s; `before` when none was.
Twist acting_command(const DelayLine<Twist>& sent, double t, double command_latency_s,
                     const Twist& before = {});

/// The pose at `act_s` dead-reckoned from `pose` measured at `pose_s`, with the commands of
/// `sent` (sent at their times, each acting from its time + command_latency_s until the next
/// acts; before the first: `before`), integrated exactly (eq. 2) piecewise. act_s <= pose_s
/// returns `pose`.
Pose2 predict_pose(const Pose2& pose, double pose_s, double act_s, const DelayLine<Twist>& sent,
                   double command_latency_s, const Twist& before = {});

/// A lidar scan re-expressed in another robot frame (scan_in_frame).
struct FrameScan {
  std::vector<double> ranges;  ///< metres from the frame's origin; NaN = no return
  std::vector<double> angles;  ///< robot frame of `frame`, (-pi, pi]
};

/// The scan (`ranges` at `angles`, robot frame of `scan_pose`; NaN = no return) as seen from
/// `frame`: every return's world point p_s + r·(cos(θ_s + a), sin(θ_s + a)) in polar
/// coordinates about `frame`; a beam without a return keeps NaN at its direction turned by
/// θ_s − θ_frame. With latency the decision reads the scan in the frame of its (predicted) pose,
/// not the one the scan was taken at. The extra entries of the longer span are ignored.
void scan_in_frame(const Pose2& scan_pose, const Pose2& frame, std::span<const double> ranges,
                   std::span<const double> angles, FrameScan& out);

}  // namespace agv
