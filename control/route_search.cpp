#include "control/route_search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace agv {

namespace {

constexpr float kUnreached = std::numeric_limits<float>::infinity();
/// Crossing times closer than this count as passing through a cell corner.
constexpr double kCornerTie = 1e-9;

enum class NodeState : std::uint8_t { unseen, open, closed };

/// Time (fraction of the segment) to the first cell border along one axis, and between borders.
struct AxisWalk {
  int step = 0;
  double next = std::numeric_limits<double>::infinity();
  double delta = std::numeric_limits<double>::infinity();
  AxisWalk(double from, double to, int cell) {
    const double d = to - from;
    if (d == 0.0) return;
    step = d > 0.0 ? 1 : -1;
    delta = 1.0 / std::abs(d);
    next = (d > 0.0 ? cell + 1.0 - from : from - cell) * delta;
  }
};

/// Lazy Theta* over one grid level: per-cell cost, parent and state, and the open list.
class LazyThetaStar {
 public:
  LazyThetaStar(const ClearGrid& grid, Vec2 a, Vec2 b)
      : g_(grid), a_(a), b_(b), start_(cell(a)), goal_(cell(b)) {
    const std::size_t n = static_cast<std::size_t>(g_.width) * static_cast<std::size_t>(g_.height);
    cost_.assign(n, kUnreached);
    parent_.assign(n, -1);
    state_.assign(n, NodeState::unseen);
  }

  std::vector<Vec2> run() {
    if (start_ == goal_) return {a_, b_};
    at(cost_, start_) = 0.0f;
    at(parent_, start_) = start_;
    push(start_);
    while (!open_.empty()) {
      std::pop_heap(open_.begin(), open_.end(), worse);
      const Entry e = open_.back();
      open_.pop_back();
      if (at(state_, e.node) == NodeState::closed || e.g != at(cost_, e.node)) continue;  // stale
      set_vertex(e.node);
      if (e.node == goal_) return path();
      at(state_, e.node) = NodeState::closed;
      expand(e.node);
    }
    return {};
  }

 private:
  struct Entry {
    float f;
    float g;
    int node;
  };
  /// Heap order: the smallest f on top, then the largest g (deeper), then the smallest index.
  static bool worse(const Entry& x, const Entry& y) {
    if (x.f != y.f) return x.f > y.f;
    if (x.g != y.g) return x.g < y.g;
    return x.node > y.node;
  }
  template <class T>
  static T& at(std::vector<T>& v, int i) {
    return v[static_cast<std::size_t>(i)];
  }

  int cell(Vec2 p) const {
    return static_cast<int>(std::floor(p.y)) * g_.width + static_cast<int>(std::floor(p.x));
  }
  Vec2 position(int node) const {
    if (node == start_) return a_;
    if (node == goal_) return b_;
    const int x = node % g_.width, y = node / g_.width;
    return {x + 0.5, y + 0.5};
  }
  float distance(int from, int to) const {
    return static_cast<float>(norm(position(to) - position(from)));
  }
  void push(int node) {
    const float g = at(cost_, node);
    open_.push_back({g + static_cast<float>(norm(b_ - position(node))), g, node});
    std::push_heap(open_.begin(), open_.end(), worse);
  }
  /// True when the move from `node` by (dx, dy) stays on free cells (a diagonal passes two).
  bool can_move(int node, int dx, int dy) const {
    const int x = node % g_.width, y = node / g_.width;
    if (!g_.is_free(x + dx, y + dy)) return false;
    return dx == 0 || dy == 0 || (g_.is_free(x + dx, y) && g_.is_free(x, y + dy));
  }

  /// Offers every open neighbour the path through s's parent (assumed in sight: checked when
  /// the neighbour is expanded).
  void expand(int s) {
    const int p = at(parent_, s);
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !can_move(s, dx, dy)) continue;
        const int n = s + dy * g_.width + dx;
        if (at(state_, n) == NodeState::closed) continue;
        at(state_, n) = NodeState::open;
        const float c = at(cost_, p) + distance(p, n);
        if (c < at(cost_, n)) {
          at(cost_, n) = c;
          at(parent_, n) = p;
          push(n);
        }
      }
    }
  }

  /// Lazy Theta*'s check: if s cannot see its parent, its parent becomes the best closed
  /// neighbour (one exists: the cell that opened s).
  void set_vertex(int s) {
    const int p = at(parent_, s);
    if (p == s || line_of_sight(g_, position(p), position(s))) return;
    float best = kUnreached;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if ((dx == 0 && dy == 0) || !can_move(s, dx, dy)) continue;
        const int n = s + dy * g_.width + dx;
        if (at(state_, n) != NodeState::closed) continue;
        const float c = at(cost_, n) + distance(n, s);
        if (c < best) {
          best = c;
          at(parent_, s) = n;
        }
      }
    }
    at(cost_, s) = best;
  }

  std::vector<Vec2> path() {
    std::vector<Vec2> out;
    for (int n = goal_; n != start_; n = at(parent_, n)) out.push_back(position(n));
    out.push_back(a_);
    std::reverse(out.begin(), out.end());
    return out;
  }

  const ClearGrid& g_;
  Vec2 a_, b_;
  int start_, goal_;
  std::vector<float> cost_;
  std::vector<int> parent_;
  std::vector<NodeState> state_;
  std::vector<Entry> open_;
};

}  // namespace

bool line_of_sight(const ClearGrid& grid, Vec2 a, Vec2 b) {
  int x = static_cast<int>(std::floor(a.x)), y = static_cast<int>(std::floor(a.y));
  const int ex = static_cast<int>(std::floor(b.x)), ey = static_cast<int>(std::floor(b.y));
  if (!grid.is_free(x, y) || !grid.is_free(ex, ey)) return false;
  AxisWalk wx(a.x, b.x, x), wy(a.y, b.y, y);
  // Amanatides & Woo's traversal, counted by the cells left to cross so rounding cannot loop.
  for (int left = std::abs(ex - x) + std::abs(ey - y); left > 0;) {
    if (std::abs(wx.next - wy.next) <= kCornerTie) {  // through a corner: both sides count
      if (!grid.is_free(x + wx.step, y) || !grid.is_free(x, y + wy.step)) return false;
      x += wx.step;
      y += wy.step;
      wx.next += wx.delta;
      wy.next += wy.delta;
      left -= 2;
    } else if (wx.next < wy.next) {
      x += wx.step;
      wx.next += wx.delta;
      --left;
    } else {
      y += wy.step;
      wy.next += wy.delta;
      --left;
    }
    if (!grid.is_free(x, y)) return false;
  }
  return true;
}

std::vector<Vec2> any_angle_path(const ClearGrid& grid, Vec2 a, Vec2 b) {
  if (!grid.is_free(static_cast<int>(std::floor(a.x)), static_cast<int>(std::floor(a.y))) ||
      !grid.is_free(static_cast<int>(std::floor(b.x)), static_cast<int>(std::floor(b.y))))
    return {};
  return LazyThetaStar(grid, a, b).run();
}

void pull_string(const ClearGrid& grid, std::vector<Vec2>& path) {
  if (path.size() <= 2) return;
  std::vector<Vec2> out{path.front()};
  for (std::size_t i = 0; i + 1 < path.size();) {
    std::size_t j = path.size() - 1;
    while (j > i + 1 && !line_of_sight(grid, path[i], path[j])) --j;
    out.push_back(path[j]);
    i = j;
  }
  path = std::move(out);
}

}  // namespace agv
