// The simulator's per-vehicle loops on its WorkerPool (sim/worker_pool.hpp). Each loop writes
// only its own vehicles' results, its thread's scratch and its block's lists; what is shared
// (events, contacts, metrics, the occupancy grid) is merged afterwards on the calling thread in
// vehicle order. So a step is bit for bit the same with any number of threads
// (docs/algorithms.md "Parallel stepping").
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "sim/map_geometry.hpp"
#include "sim/simulator.hpp"
#include "sim/worker_pool.hpp"

namespace agv {

namespace {

/// Vehicles per block of work: a decision costs about 5–20 µs, so a block is 0.1–0.3 ms, long
/// against the hand-out (one atomic add) and short against a step.
constexpr std::size_t kBlock = 16;

std::size_t blocks_of(std::size_t n) { return (n + kBlock - 1) / kBlock; }

/// The nearest obstacle to a body of `radius` at p: clearance of its surface (negative in
/// contact) and the obstacle's id ("map" for a map cell). Map cells count within `reach` of the
/// body (the lidar's range: nothing farther matters to a decision); +inf when nothing is near.
std::pair<double, std::string> nearest_obstacle(const World& w, const std::vector<Disc>& moving,
                                                Vec2 p, double radius, double reach) {
  double best = std::numeric_limits<double>::infinity();
  std::string best_id;
  for (const auto& o : w.obstacles) {
    const double c = clearance(o.shape, p) - radius;
    if (c < best) {
      best = c;
      best_id = o.id;
    }
  }
  if (w.map) {
    const double c = map_clearance(*w.map, p, radius + reach).distance_m - radius;
    if (c < best) {
      best = c;
      best_id = "map";
    }
  }
  for (std::size_t k = 0; k < moving.size(); ++k) {
    const double c = norm(moving[k].center - p) - moving[k].radius_m - radius;
    if (c < best) {
      best = c;
      best_id = w.dynamic_obstacles[k].id;
    }
  }
  return {best, best_id};
}

}  // namespace

unsigned Simulator::threads() const { return pool_->size(); }

void Simulator::decide_vehicles(const DecisionContext& ctx, double dt) {
  block_events_.resize(blocks_of(states_.size()));
  pool_->for_blocks(states_.size(), kBlock, [&](std::size_t begin, std::size_t end, unsigned) {
    std::vector<SimEvent>& events = block_events_[begin / kBlock];
    events.clear();
    for (std::size_t i = begin; i < end; ++i) decide(i, ctx, dt, events);
  });
  for (const std::vector<SimEvent>& events : block_events_)
    for (const SimEvent& e : events) {
      if (e.kind == EventKind::no_free_direction) ++metrics_.no_free_direction_events;
      step_events_.push_back(e);
    }
}

void Simulator::scan_vehicles(const std::vector<std::uint8_t>& due) {
  pool_->for_blocks(due.size(), kBlock, [&](std::size_t begin, std::size_t end, unsigned w) {
    for (std::size_t i = begin; i < end; ++i)
      if (due[i]) scan_vehicle(i, scan_scratch_[w]);
  });
}

void Simulator::find_nearest_obstacles() {
  const std::size_t n = states_.size();
  nearest_.resize(n);
  const double reach = scenario_.params.lidar.range_max_m;
  pool_->for_blocks(n, kBlock, [&](std::size_t begin, std::size_t end, unsigned) {
    for (std::size_t i = begin; i < end; ++i)
      nearest_[i] = nearest_obstacle(scenario_.world, moving_, states_[i].pose.position(),
                                     states_[i].body_radius_m, reach);
  });
}

double Simulator::find_vehicle_contacts(double reach) {
  const std::size_t n = states_.size();
  const std::vector<Vec2>& pos = pos_;
  block_contacts_.resize(blocks_of(n));
  block_min_distance_.assign(blocks_of(n), std::numeric_limits<double>::infinity());
  pool_->for_blocks(n, kBlock, [&](std::size_t begin, std::size_t end, unsigned w) {
    auto& contacts = block_contacts_[begin / kBlock];
    double& least = block_min_distance_[begin / kBlock];
    contacts.clear();
    for (std::size_t i = begin; i < end; ++i)
      neighbours_.query(pos[i], reach, scan_scratch_[w].query, [&](std::size_t j) {
        if (j <= i) return;
        const double d = norm(pos[i] - pos[j]);
        least = std::min(least, d);
        if (d < states_[i].body_radius_m + states_[j].body_radius_m) contacts.emplace_back(i, j);
      });
  });
  contacts_.clear();
  double least = std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < block_contacts_.size(); ++b) {
    contacts_.insert(contacts_.end(), block_contacts_[b].begin(), block_contacts_[b].end());
    least = std::min(least, block_min_distance_[b]);
  }
  return least;
}

}  // namespace agv
