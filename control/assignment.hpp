#pragma once
// Matching n points to n goals for large n, where the Hungarian method (formation.hpp,
// min_cost_assignment, O(n³)) is too slow: an ε-scaling auction on the squared distances
// (Bertsekas 1988; costs computed on the fly, no n × n matrix), then pairwise swaps until no
// swap of two goals lowers the cost. The result keeps the property CAPT's separation bound rests
// on, (s_i − s_j)·(g_σ(i) − g_σ(j)) ≥ 0 for every pair (docs/algorithms.md "Slot assignment").
#include <cstddef>
#include <span>
#include <vector>

#include "control/geometry.hpp"

namespace agv {

/// Parameters of the large-n assignment. Defaults: our choice, measured in docs/benchmarks.md.
struct AuctionParams {
  /// First ε as a fraction of the largest cost; each phase divides it by `epsilon_divisor`.
  double first_epsilon_fraction = 0.1;
  double epsilon_divisor = 10.0;  ///< ε reduction per phase (Bertsekas: 4–10)
  /// Last phase's ε as a fraction of the largest cost: the auction's result is within n·ε of the
  /// optimum before the swap pass (which only lowers the cost). 1e-4: 999 followers end 0.006 %
  /// above the optimum in 4 phases; 1e-6 reaches it exactly there but needs 1.7× the bids.
  double last_epsilon_fraction = 1e-4;
  int max_swap_passes = 64;  ///< O(n²) each; in practice 1–3 are needed
};

/// A permutation σ (result[k] = goal index of point k) with Σ_k |from[k] − to[σ(k)]|² within
/// n·ε of the minimum and swap-stable (is_swap_stable). Deterministic: ties go to the lowest
/// goal index. Throws std::invalid_argument unless both have the same size and every coordinate
/// is finite. Empty in, empty out.
std::vector<std::size_t> auction_assignment(std::span<const Vec2> from, std::span<const Vec2> to,
                                            const AuctionParams& p = {});

/// Swaps the goals of pairs i < j while (from_i − from_j)·(to_σ(i) − to_σ(j)) < 0 (each swap
/// lowers the cost by twice that amount), in passes over all pairs until a pass swaps none or
/// `max_passes` passes ran. Returns the number of swaps made.
std::size_t make_swap_stable(std::span<const Vec2> from, std::span<const Vec2> to,
                             std::vector<std::size_t>& assignment, int max_passes);

/// True when no pair i < j has (from_i − from_j)·(to_σ(i) − to_σ(j)) < 0.
bool is_swap_stable(std::span<const Vec2> from, std::span<const Vec2> to,
                    const std::vector<std::size_t>& assignment);

}  // namespace agv
