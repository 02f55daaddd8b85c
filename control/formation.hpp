#pragma once
// Formation over a communication graph, eq. (9): slots in the leader's body frame, a graph with
// adjacency A (a_ij > 0: i receives from j) and leader reception C, checked for a spanning tree
// rooted at the leader.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "control/enum_names.hpp"
#include "control/geometry.hpp"

namespace agv {

enum class FormationShape { triangle, line_abreast, column, wedge, diamond, custom };
inline constexpr EnumName<FormationShape> kFormationShapeNames[] = {
    {FormationShape::triangle, "triangle"}, {FormationShape::line_abreast, "line_abreast"},
    {FormationShape::column, "column"},     {FormationShape::wedge, "wedge"},
    {FormationShape::diamond, "diamond"},   {FormationShape::custom, "custom"}};

const char* to_string(FormationShape s);
std::optional<FormationShape> parse_formation_shape(const std::string& s);

/// Slot offsets in the leader's body frame (x forward, y left) for `followers` followers, spaced
/// `spacing_m` apart. Slot k belongs to the k-th follower. Triangle with two followers is
/// (-d·√3/2, +d/2), (-d·√3/2, -d/2): an equilateral triangle of side d behind the leader.
/// Every two slots, and every slot and the leader (origin), are at least `spacing_m` apart.
/// Returns no slots for `custom` (the caller supplies offsets) or a spacing that is not > 0.
std::vector<Vec2> formation_slots(FormationShape shape, std::size_t followers, double spacing_m);

/// Slots indexed by vehicle (0..n-1) from slots indexed by follower (followers in index order,
/// skipping the leader); the leader's entry is the origin. Throws std::invalid_argument unless
/// follower_slots.size() == n-1 and leader < n.
std::vector<Vec2> vehicle_slots(const std::vector<Vec2>& follower_slots, std::size_t n,
                                std::size_t leader);

/// How followers are matched to slots. `fixed`: follower k takes slot k (the paper's roles, the
/// default). `optimal`: the matching that minimises the sum of squared distances between the
/// followers' start positions and their slots (CAPT, Turpin, Michael & Kumar 2014: on synchronised
/// straight paths two vehicles stay ≥ min(start separation, slot separation)/√2 apart).
enum class SlotAssignment { fixed, optimal };
inline constexpr EnumName<SlotAssignment> kSlotAssignmentNames[] = {
    {SlotAssignment::fixed, "fixed"}, {SlotAssignment::optimal, "optimal"}};

const char* to_string(SlotAssignment a);  ///< "fixed" | "optimal"
std::optional<SlotAssignment> parse_slot_assignment(const std::string& s);

/// Minimum-cost perfect matching on a square cost matrix (Hungarian method with potentials,
/// O(n³)): result[row] = column. Deterministic: ties go to the lowest column index reached first.
/// Throws std::invalid_argument when the matrix is not square or has a non-finite entry. An empty
/// matrix gives an empty result.
std::vector<std::size_t> min_cost_assignment(const std::vector<std::vector<double>>& cost);

/// Up to this many followers `optimal` is exact (min_cost_assignment, O(n³): 30 ms at 299);
/// above it, auction_assignment (control/assignment.hpp: within n·ε of the optimum and
/// swap-stable, the property the CAPT separation bound needs).
inline constexpr std::size_t kExactAssignmentMaxFollowers = 300;

/// Follower slots reordered so that follower k's slot is the one `optimal` assignment gives it:
/// cost(k, m) = |follower_positions[k] − (leader + R(θ_L)·slots[m])|², minimised exactly up to
/// kExactAssignmentMaxFollowers followers, by the auction above. Returns `slots` unchanged
/// when it is empty. Throws std::invalid_argument unless both have the same size (or a
/// coordinate is not finite, above the exact range).
std::vector<Vec2> optimal_slot_assignment(const std::vector<Vec2>& slots, const Pose2& leader,
                                          const std::vector<Vec2>& follower_positions);

/// Communication graph over N vehicles (index 0..N-1, one of them the leader).
class FormationGraph {
 public:
  /// `adjacency` is N×N, a_ij > 0 when i receives from j; the leader's row must be zero.
  /// Returns an error message when the matrix is malformed or has no spanning tree rooted at the
  /// leader (a follower that no directed path from the leader reaches).
  static std::optional<FormationGraph> create(std::vector<std::vector<double>> adjacency,
                                              std::size_t leader, std::string* error);
  /// Star: every follower receives from the leader (the paper's Fig. 4 for N = 3). Throws
  /// std::invalid_argument when leader >= n.
  static FormationGraph star(std::size_t n, std::size_t leader);
  /// From the follower-only adjacency (paper's ζ, followers in index order skipping the leader)
  /// and the leader reception C = diag(b_i).
  static std::optional<FormationGraph> from_followers(
      const std::vector<std::vector<double>>& follower_adjacency,
      const std::vector<double>& leader_reception, std::size_t n, std::size_t leader,
      std::string* error);

  std::size_t size() const { return a_.size(); }
  std::size_t leader() const { return leader_; }
  double a(std::size_t i, std::size_t j) const { return a_[i][j]; }
  /// b_i of C: weight with which i hears the leader directly.
  double leader_reception(std::size_t i) const { return a_[i][leader_]; }
  /// Neighbours j of i (a_ij > 0), ascending.
  const std::vector<std::size_t>& neighbours(std::size_t i) const { return neighbours_[i]; }
  /// Laplacian L = D - A.
  std::vector<std::vector<double>> laplacian() const;

 private:
  std::vector<std::vector<double>> a_;
  std::vector<std::vector<std::size_t>> neighbours_;
  std::size_t leader_ = 0;
};

/// Eq. (9) with body-frame slots: u_f,i = Σ_j a_ij (p_j + R(θ_L)(s_i − s_j) − p_i), where s_k is
/// vehicle k's slot, `slots` indexed by vehicle (see vehicle_slots; the leader's entry is ignored
/// and taken as the origin). Divided by Σ_j a_ij so that the term is a
/// position error in metres whatever the weights (our normalisation; equal to eq. (9) for the
/// paper's 0/1 star). Zero for a vehicle with no neighbours (the leader). Throws
/// std::invalid_argument unless i < N and positions and slots both have N entries.
Vec2 formation_error(const FormationGraph& g, std::size_t i, const std::vector<Vec2>& positions,
                     const std::vector<Vec2>& slots, double leader_heading_rad);

/// World position of vehicle i's slot relative to the leader's pose.
Vec2 slot_position(const Pose2& leader, Vec2 slot_body);

}  // namespace agv
