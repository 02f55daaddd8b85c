#pragma once
// A condition per item (e.g. "vehicle i has no free direction") that raises an alarm once it has
// held for a threshold and clears it when it stops holding. Pure: the caller passes the time.
#include <cstddef>
#include <vector>

namespace agv {

class ConditionTimer {
 public:
  enum class Change { none, raise, clear };

  /// `threshold`: how long (in the unit of the times passed to update) the condition must hold.
  explicit ConditionTimer(double threshold) : threshold_(threshold) {}
  void set_threshold(double threshold) { threshold_ = threshold; }

  /// Item i's condition at time t: raise once it has held for the threshold without a break,
  /// clear when it stops holding after a raise, none otherwise.
  Change update(std::size_t i, bool holds, double t) {
    if (i >= items_.size()) items_.resize(i + 1);
    Item& it = items_[i];
    if (!holds) {
      const bool was_raised = it.raised;
      it = Item{};
      return was_raised ? Change::clear : Change::none;
    }
    if (!it.holding) {
      it.holding = true;
      it.since = t;
    }
    if (it.raised || t - it.since < threshold_) return Change::none;
    it.raised = true;
    return Change::raise;
  }

 private:
  struct Item {
    bool holding = false;
    bool raised = false;
    double since = 0.0;
  };
  double threshold_;
  std::vector<Item> items_;
};

}  // namespace agv
