#include "control/assignment.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>
#include <utility>

namespace agv {

namespace {

constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

void check_points(std::span<const Vec2> from, std::span<const Vec2> to) {
  if (from.size() != to.size())
    throw std::invalid_argument("auction_assignment: one goal per point needed");
  auto finite = [](const Vec2& v) { return std::isfinite(v.x) && std::isfinite(v.y); };
  if (!std::all_of(from.begin(), from.end(), finite) || !std::all_of(to.begin(), to.end(), finite))
    throw std::invalid_argument("auction_assignment: non-finite coordinate");
}

/// An upper bound of every |from_k − to_m|²: the squared diagonal of both sets' bounding box.
double largest_cost(std::span<const Vec2> from, std::span<const Vec2> to) {
  double lo_x = from[0].x, hi_x = from[0].x, lo_y = from[0].y, hi_y = from[0].y;
  for (const auto pts : {from, to})
    for (const Vec2& v : pts) {
      lo_x = std::min(lo_x, v.x);
      hi_x = std::max(hi_x, v.x);
      lo_y = std::min(lo_y, v.y);
      hi_y = std::max(hi_y, v.y);
    }
  return (hi_x - lo_x) * (hi_x - lo_x) + (hi_y - lo_y) * (hi_y - lo_y);
}

/// The goals as structure of arrays with their prices (the bid loop's data, vectorisable).
struct Market {
  std::vector<double> gx, gy, price;
  std::vector<std::size_t> owner;  ///< point holding goal j, kNone if free
};

/// Point (sx, sy) bids: the goal j1 of least cost + price, raised by the margin over the second
/// best plus ε. Returns j1; ties go to the lowest index. (Four interleaved branch-free lanes
/// measured no faster: the branches are well predicted.)
std::size_t bid(Market& m, double sx, double sy, double eps) {
  const std::size_t n = m.gx.size();
  double m1 = std::numeric_limits<double>::infinity(), m2 = m1;
  std::size_t j1 = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const double dx = m.gx[j] - sx, dy = m.gy[j] - sy;
    const double t = dx * dx + dy * dy + m.price[j];
    if (t < m2) {
      if (t < m1) {
        m2 = m1;
        m1 = t;
        j1 = j;
      } else {
        m2 = t;
      }
    }
  }
  // One goal only: any raise works; ε keeps prices moving.
  m.price[j1] += (std::isfinite(m2) ? m2 - m1 : 0.0) + eps;
  return j1;
}

/// One ε phase: every point starts unassigned and bids (in a FIFO queue, lowest index first)
/// until each holds a goal. Prices carry over from the last phase.
void auction_phase(std::span<const Vec2> from, Market& m, std::vector<std::size_t>& goal_of,
                   double eps) {
  const std::size_t n = from.size();
  std::fill(m.owner.begin(), m.owner.end(), kNone);
  std::fill(goal_of.begin(), goal_of.end(), kNone);
  std::deque<std::size_t> queue;
  for (std::size_t k = 0; k < n; ++k) queue.push_back(k);
  while (!queue.empty()) {
    const std::size_t k = queue.front();
    queue.pop_front();
    const std::size_t j = bid(m, from[k].x, from[k].y, eps);
    if (m.owner[j] != kNone) {
      goal_of[m.owner[j]] = kNone;
      queue.push_back(m.owner[j]);
    }
    m.owner[j] = k;
    goal_of[k] = j;
  }
}

}  // namespace

std::vector<std::size_t> auction_assignment(std::span<const Vec2> from, std::span<const Vec2> to,
                                            const AuctionParams& p) {
  check_points(from, to);
  const std::size_t n = from.size();
  std::vector<std::size_t> goal_of(n);
  if (n == 0) return goal_of;
  const double c_max = largest_cost(from, to);
  if (!(c_max > 0.0)) {  // every point and goal coincide: any matching is optimal
    for (std::size_t k = 0; k < n; ++k) goal_of[k] = k;
    return goal_of;
  }
  Market m;
  m.gx.resize(n);
  m.gy.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    m.gx[j] = to[j].x;
    m.gy[j] = to[j].y;
  }
  m.price.assign(n, 0.0);
  m.owner.assign(n, kNone);
  const double last = c_max * p.last_epsilon_fraction;
  for (double eps = c_max * p.first_epsilon_fraction;; eps /= p.epsilon_divisor) {
    eps = std::max(eps, last);
    auction_phase(from, m, goal_of, eps);
    if (eps <= last) break;
  }
  make_swap_stable(from, to, goal_of, p.max_swap_passes);
  return goal_of;
}

std::size_t make_swap_stable(std::span<const Vec2> from, std::span<const Vec2> to,
                             std::vector<std::size_t>& assignment, int max_passes) {
  const std::size_t n = from.size();
  std::vector<Vec2> g(n);  // the assigned goals, kept beside the points for the O(n²) scan
  for (std::size_t k = 0; k < n; ++k) g[k] = to[assignment[k]];
  std::size_t swaps = 0;
  for (int pass = 0; pass < max_passes; ++pass) {
    std::size_t in_pass = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        const double d = (from[i].x - from[j].x) * (g[i].x - g[j].x) +
                         (from[i].y - from[j].y) * (g[i].y - g[j].y);
        if (d < 0.0) {
          std::swap(g[i], g[j]);
          std::swap(assignment[i], assignment[j]);
          ++in_pass;
        }
      }
    swaps += in_pass;
    if (in_pass == 0) break;
  }
  return swaps;
}

bool is_swap_stable(std::span<const Vec2> from, std::span<const Vec2> to,
                    const std::vector<std::size_t>& assignment) {
  for (std::size_t i = 0; i < from.size(); ++i)
    for (std::size_t j = i + 1; j < from.size(); ++j)
      if (dot(from[i] - from[j], to[assignment[i]] - to[assignment[j]]) < 0.0) return false;
  return true;
}

}  // namespace agv
