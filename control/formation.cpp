#include "control/formation.hpp"

#include "control/assignment.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>

namespace agv {

namespace {

constexpr double kSqrt3 = 1.7320508075688772;     // √3
constexpr double kSqrt1_2 = 0.70710678118654752;  // 1/√2
/// Half-angle of the wedge's arms from the leader's rear axis. Two vehicles at distance m·d on
/// opposite arms are at least 2·d·sin(35°) = 1.147·d apart; anything >= 30° keeps them >= d.
constexpr double kWedgeHalfAngleRad = 35.0 * kPi / 180.0;

void set_error(std::string* error, std::string message) {
  if (error) *error = std::move(message);
}

}  // namespace

const char* to_string(FormationShape s) { return enum_name(kFormationShapeNames, s, "unknown"); }

std::optional<FormationShape> parse_formation_shape(const std::string& s) {
  return enum_parse(kFormationShapeNames, s);
}

const char* to_string(SlotAssignment a) { return enum_name(kSlotAssignmentNames, a, "fixed"); }

std::optional<SlotAssignment> parse_slot_assignment(const std::string& s) {
  return enum_parse(kSlotAssignmentNames, s);
}

// Hungarian method, shortest augmenting paths with row/column potentials u, v (Kuhn–Munkres in
// the O(n³) form of Jonker–Volgenant's Dijkstra-like scan). Rows are added one at a time; for
// each, columns are scanned by reduced cost c(i,j) − u_i − v_j until a free column is reached,
// then the path is flipped. 1-based internally, column 0 is the virtual start.
std::vector<std::size_t> min_cost_assignment(const std::vector<std::vector<double>>& cost) {
  const std::size_t n = cost.size();
  for (const auto& row : cost) {
    if (row.size() != n)
      throw std::invalid_argument("min_cost_assignment: cost matrix is not square");
    for (double c : row)
      if (!std::isfinite(c)) throw std::invalid_argument("min_cost_assignment: non-finite cost");
  }
  if (n == 0) return {};
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(n + 1, 0.0);
  std::vector<std::size_t> p(n + 1, 0), way(n + 1, 0);  // p[j]: row matched to column j
  std::vector<double> minv(n + 1);
  std::vector<char> used(n + 1);
  for (std::size_t i = 1; i <= n; ++i) {
    p[0] = i;
    std::size_t j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const std::size_t i0 = p[j0];
      double delta = kInf;
      std::size_t j1 = 0;
      for (std::size_t j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (std::size_t j = 0; j <= n; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {  // flip the augmenting path back to the start
      const std::size_t j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<std::size_t> result(n, 0);
  for (std::size_t j = 1; j <= n; ++j) result[p[j] - 1] = j - 1;
  return result;
}

std::vector<Vec2> optimal_slot_assignment(const std::vector<Vec2>& slots, const Pose2& leader,
                                          const std::vector<Vec2>& follower_positions) {
  if (slots.size() != follower_positions.size())
    throw std::invalid_argument("optimal_slot_assignment: one position per slot needed");
  if (slots.empty()) return slots;
  std::vector<Vec2> goals(slots.size());
  for (std::size_t m = 0; m < slots.size(); ++m) goals[m] = slot_position(leader, slots[m]);
  std::vector<std::size_t> col;
  if (slots.size() <= kExactAssignmentMaxFollowers) {
    std::vector<std::vector<double>> cost(slots.size(), std::vector<double>(slots.size()));
    for (std::size_t m = 0; m < slots.size(); ++m)
      for (std::size_t k = 0; k < slots.size(); ++k) {
        const Vec2 d = follower_positions[k] - goals[m];
        cost[k][m] = d.x * d.x + d.y * d.y;
      }
    col = min_cost_assignment(cost);
  } else {
    col = auction_assignment(follower_positions, goals);
  }
  std::vector<Vec2> out(slots.size());
  for (std::size_t k = 0; k < slots.size(); ++k) out[k] = slots[col[k]];
  return out;
}

// Every shape places its slots on a lattice (or two rays) whose points are >= d apart, leader
// included; docs/algorithms.md gives each formula and the argument.
std::vector<Vec2> formation_slots(FormationShape shape, std::size_t followers, double spacing_m) {
  std::vector<Vec2> out;
  if (!std::isfinite(spacing_m) || spacing_m <= 0.0 || shape == FormationShape::custom) return out;
  const double d = spacing_m;
  out.reserve(followers);
  switch (shape) {
    case FormationShape::triangle:
      // Rows of a triangular lattice behind the leader: row k has k+1 slots, left (+y) to right.
      for (std::size_t k = 1; out.size() < followers; ++k) {
        const double x = -static_cast<double>(k) * d * kSqrt3 / 2.0;
        for (std::size_t m = 0; m <= k && out.size() < followers; ++m)
          out.push_back({x, (0.5 * static_cast<double>(k) - static_cast<double>(m)) * d});
      }
      break;
    case FormationShape::line_abreast:
      // +d, −d, +2d, −2d, ... beside the leader.
      for (std::size_t k = 0; k < followers; ++k) {
        const std::size_t rank = k / 2 + 1;  // 1, 1, 2, 2, ...
        const double m = static_cast<double>(rank);
        out.push_back({0.0, (k % 2 == 0 ? m : -m) * d});
      }
      break;
    case FormationShape::column:
      for (std::size_t k = 1; k <= followers; ++k)
        out.push_back({-static_cast<double>(k) * d, 0.0});
      break;
    case FormationShape::wedge: {
      // A V opening backwards; the m-th vehicle of each arm at m·d from the leader, left first.
      const double cx = -std::cos(kWedgeHalfAngleRad), cy = std::sin(kWedgeHalfAngleRad);
      for (std::size_t k = 0; k < followers; ++k) {
        const std::size_t rank = k / 2 + 1;  // 1, 1, 2, 2, ...
        const double m = static_cast<double>(rank) * d;
        out.push_back({m * cx, (k % 2 == 0 ? 1.0 : -1.0) * m * cy});
      }
      break;
    }
    case FormationShape::diamond:
      // Square rhombus of side d, leader at the front vertex; further diamonds are stacked behind,
      // each one's front vertex the previous one's tail. Order per diamond: left, right, tail.
      for (std::size_t q = 0; out.size() < followers; ++q) {
        const double x0 = -static_cast<double>(q) * d * 2.0 * kSqrt1_2;
        const Vec2 members[3] = {{x0 - d * kSqrt1_2, d * kSqrt1_2},
                                 {x0 - d * kSqrt1_2, -d * kSqrt1_2},
                                 {x0 - 2.0 * d * kSqrt1_2, 0.0}};
        for (const Vec2& m : members)
          if (out.size() < followers) out.push_back(m);
      }
      break;
    case FormationShape::custom:
      break;
  }
  return out;
}

std::vector<Vec2> vehicle_slots(const std::vector<Vec2>& follower_slots, std::size_t n,
                                std::size_t leader) {
  if (leader >= n || follower_slots.size() + 1 != n)
    throw std::invalid_argument("vehicle_slots: need n-1 follower slots and leader < n");
  std::vector<Vec2> out(n);
  for (std::size_t i = 0, k = 0; i < n; ++i)
    if (i != leader) out[i] = follower_slots[k++];
  return out;
}

std::optional<FormationGraph> FormationGraph::create(std::vector<std::vector<double>> adjacency,
                                                     std::size_t leader, std::string* error) {
  const std::size_t n = adjacency.size();
  if (n == 0) {
    set_error(error, "the adjacency matrix is empty");
    return std::nullopt;
  }
  if (leader >= n) {
    set_error(error, "leader index " + std::to_string(leader) + " is out of range for " +
                         std::to_string(n) + " vehicles");
    return std::nullopt;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (adjacency[i].size() != n) {
      set_error(error, "adjacency row " + std::to_string(i) + " has " +
                           std::to_string(adjacency[i].size()) + " entries, expected " +
                           std::to_string(n) + " (the matrix must be square)");
      return std::nullopt;
    }
    for (std::size_t j = 0; j < n; ++j) {
      const double a = adjacency[i][j];
      if (!std::isfinite(a) || a < 0.0) {
        set_error(error, "a[" + std::to_string(i) + "][" + std::to_string(j) +
                             "] must be a finite weight >= 0");
        return std::nullopt;
      }
    }
    if (adjacency[i][i] != 0.0) {
      set_error(error, "a[" + std::to_string(i) + "][" + std::to_string(i) +
                           "] must be 0: a vehicle does not receive from itself");
      return std::nullopt;
    }
  }
  for (std::size_t j = 0; j < n; ++j) {
    if (adjacency[leader][j] != 0.0) {
      set_error(error, "the leader (vehicle " + std::to_string(leader) +
                           ") must not receive from anyone, but a[" + std::to_string(leader) +
                           "][" + std::to_string(j) + "] > 0");
      return std::nullopt;
    }
  }
  // Spanning tree rooted at the leader: information flows j → i where a_ij > 0.
  std::vector<bool> reached(n, false);
  std::deque<std::size_t> queue{leader};
  reached[leader] = true;
  while (!queue.empty()) {
    const std::size_t j = queue.front();
    queue.pop_front();
    for (std::size_t i = 0; i < n; ++i)
      if (!reached[i] && adjacency[i][j] > 0.0) {
        reached[i] = true;
        queue.push_back(i);
      }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!reached[i]) {
      set_error(error, "vehicle " + std::to_string(i) +
                           " is not reachable from the leader: the topology has no spanning tree "
                           "rooted at the leader");
      return std::nullopt;
    }

  FormationGraph g;
  g.leader_ = leader;
  g.neighbours_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j)
      if (adjacency[i][j] > 0.0) g.neighbours_[i].push_back(j);
  g.a_ = std::move(adjacency);
  return g;
}

FormationGraph FormationGraph::star(std::size_t n, std::size_t leader) {
  if (n == 0 || leader >= n) throw std::invalid_argument("FormationGraph::star: leader >= n");
  std::vector<std::vector<double>> a(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i)
    if (i != leader) a[i][leader] = 1.0;
  return *create(std::move(a), leader, nullptr);  // a star always has the spanning tree
}

std::optional<FormationGraph> FormationGraph::from_followers(
    const std::vector<std::vector<double>>& follower_adjacency,
    const std::vector<double>& leader_reception, std::size_t n, std::size_t leader,
    std::string* error) {
  if (n == 0 || leader >= n) {
    set_error(error, "leader index " + std::to_string(leader) + " is out of range for " +
                         std::to_string(n) + " vehicles");
    return std::nullopt;
  }
  const std::size_t f = n - 1;
  if (follower_adjacency.size() != f || leader_reception.size() != f) {
    set_error(error, "expected a " + std::to_string(f) + "x" + std::to_string(f) +
                         " follower adjacency and " + std::to_string(f) +
                         " leader-reception weights");
    return std::nullopt;
  }
  // Vehicle index of the p-th follower (followers in index order, skipping the leader).
  auto vehicle = [leader](std::size_t p) { return p < leader ? p : p + 1; };
  std::vector<std::vector<double>> a(n, std::vector<double>(n, 0.0));
  for (std::size_t p = 0; p < f; ++p) {
    if (follower_adjacency[p].size() != f) {
      set_error(error, "follower adjacency row " + std::to_string(p) + " has " +
                           std::to_string(follower_adjacency[p].size()) + " entries, expected " +
                           std::to_string(f));
      return std::nullopt;
    }
    for (std::size_t q = 0; q < f; ++q) a[vehicle(p)][vehicle(q)] = follower_adjacency[p][q];
    a[vehicle(p)][leader] = leader_reception[p];
  }
  return create(std::move(a), leader, error);
}

std::vector<std::vector<double>> FormationGraph::laplacian() const {
  const std::size_t n = size();
  std::vector<std::vector<double>> l(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      l[i][j] = -a_[i][j];
      l[i][i] += a_[i][j];
    }
  return l;
}

// Eq. (9) with body-frame slots, normalised by Σ_j a_ij (see the header).
Vec2 formation_error(const FormationGraph& g, std::size_t i, const std::vector<Vec2>& positions,
                     const std::vector<Vec2>& slots, double leader_heading_rad) {
  const std::size_t n = g.size();
  if (i >= n || positions.size() != n || slots.size() != n)
    throw std::invalid_argument("formation_error: need i < N and N positions and N slots");
  auto slot = [&](std::size_t k) { return k == g.leader() ? Vec2{} : slots[k]; };
  Vec2 sum{};
  double weight = 0.0;
  for (std::size_t j : g.neighbours(i)) {
    const double a = g.a(i, j);
    sum += a * (positions[j] + rotate(slot(i) - slot(j), leader_heading_rad) - positions[i]);
    weight += a;
  }
  return weight > 0.0 ? Vec2{sum.x / weight, sum.y / weight} : Vec2{};
}

Vec2 slot_position(const Pose2& leader, Vec2 slot_body) {
  return leader.position() + rotate(slot_body, leader.theta);
}

}  // namespace agv
