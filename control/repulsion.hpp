#pragma once
// Inter-vehicle repulsion, eq. (10)-(12): artificial potential field between vehicles.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "control/geometry.hpp"
#include "control/param_range.hpp"

namespace agv {

struct RepulsionParams {
  double r_in_m = 0.15;  ///< rigid-body radius, paper Table 3
  double r_out_m = 1.0;  ///< repulsion range, paper Table 3
  double k = -2.0;       ///< decay coefficient (1/m), paper Table 3
  /// Empty when valid; otherwise one message per field out of its range or ordering broken.
  std::vector<std::string> validate() const;
};

/// Every field of RepulsionParams with its range, in the order of a scenario file's "repulsion"
/// object. k = 0 is admitted: a constant push within r_out, still bounded. k > 0 is not: the
/// push would grow with distance, so far neighbours would outweigh the nearest one.
inline constexpr ParamField<RepulsionParams> kRepulsionFields[] = {
    {.name = "r_in_m", .real = &RepulsionParams::r_in_m, .range = kPositiveRange},
    {.name = "r_out_m", .real = &RepulsionParams::r_out_m, .range = kPositiveRange},
    {.name = "k",
     .real = &RepulsionParams::k,
     .range = {-kUnbounded, false, 0.0, false},
     .note = "(a decay)"}};

/// Orderings between RepulsionParams fields. r_out >= 2·r_in: contacts (d < 2·r_in) are found
/// among the pairs within r_out, so r_out below 2·r_in would miss some; at equality eq. (11)'s
/// band [2·r_in, r_out] is one point and the push is constant up to r_out, which still works.
inline constexpr ParamOrder<RepulsionParams> kRepulsionOrders[] = {
    {.first = "r_in_m",
     .first_member = &RepulsionParams::r_in_m,
     .second = "r_out_m",
     .second_member = &RepulsionParams::r_out_m,
     .strict = false,
     .factor = 2.0}};

/// Eq. (10)-(11) for one pair at distance d: e^{k·d} for d <= r_out, the value at 2·r_in below
/// 2·r_in (saturated instead of the paper's zero, see docs/algorithms.md), 0 beyond r_out.
double repulsion_magnitude(double distance_m, const RepulsionParams& p);

struct RepulsionResult {
  std::vector<Vec2> force;        ///< u_c,i: sum over neighbours within r_out
  std::vector<double> magnitude;  ///< |u_c,i| (the paper's Fig. 11)
  std::vector<std::pair<std::size_t, std::size_t>> contacts;  ///< pairs closer than 2·r_in (i<j)
  double min_distance_m = 0.0;  ///< smallest pairwise distance seen within r_out (inf if none)
};

/// Eq. (12) over every pair within r_out (sensing, not the communication graph). Uses a uniform
/// hash grid of cell r_out, so the cost is O(N·k) for k neighbours, not O(N²). Each vehicle's
/// terms are summed in ascending order of the other vehicle's index, so the result is
/// bit-identical to the plain double loop. Coincident vehicles are pushed apart along x (the lower
/// index towards +x); vehicles with a non-finite position take no part.
void compute_repulsion(const std::vector<Vec2>& positions, const RepulsionParams& p,
                       RepulsionResult& out);

}  // namespace agv
