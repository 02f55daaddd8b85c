#include "control/vfh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace agv {

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kTwoPi = 2.0 * kPi;
// MATLAB compares candidate-to-sector distances and costs against sqrt(eps(double)).
const double kMatlabTolerance = std::sqrt(kEps);
// Cost ties in the paper and classic variants (any tolerance well below a sector works).
constexpr double kCostTieTolerance = 1e-9;

/// MATLAB's robotics.internal.wrapToPi: values in [-pi, pi] are untouched; positive odd
/// multiples of pi map to pi, negative ones to -pi (MATLAB rule 3).
double matlab_wrap_to_pi(double a) {
  if (a >= -kPi && a <= kPi) return a;
  const double t = a + kPi;
  double m = t - std::floor(t / kTwoPi) * kTwoPi;  // MATLAB mod(t, 2*pi)
  if (m == 0.0 && t > 0.0) m = kTwoPi;
  // Only non-finite input (→ NaN) or rounding for huge |a| can leave [−π, π]; keep the invariant.
  return std::clamp(m - kPi, -kPi, kPi);
}

/// The target as the pipeline uses it: wrapped like MATLAB; a non-finite target means
/// "straight ahead" (MATLAB rejects it at its input validation).
double pipeline_target(double target) {
  return std::isfinite(target) ? matlab_wrap_to_pi(target) : 0.0;
}

/// |angdiff(a, b)| with MATLAB's wrapping.
double abs_angdiff(double a, double b) { return std::abs(matlab_wrap_to_pi(b - a)); }

/// Wraps to [0, 2pi) (the paper's α range in Step 1).
double wrap_two_pi(double a) {
  double m = a - std::floor(a / kTwoPi) * kTwoPi;
  if (m >= kTwoPi) m = 0.0;  // a tiny negative a rounds up to 2pi
  return m;
}

/// The sector searches' shortcut. u is a position in midpoint-index units (m_k sits at u = k).
/// The midpoints and u carry rounding errors below 1e-11 index units for N ≤ kMaxSectors (a few
/// ulps of values up to N), so when u lies more than kIndexSlack from every integer, m_⌊u⌋ < x <
/// m_⌊u⌋+1 and both "first k with m_k ≥ x" and "first k with m_k > x" are ⌊u⌋ + 1, no midpoint
/// read. Returns −1 otherwise (near a midpoint, outside (0, N), NaN): the caller compares.
constexpr double kIndexSlack = 1e-6;
int clear_sector_bound(double u, int n) {
  if (!(u > 0.0 && u < n)) return -1;
  const int f = static_cast<int>(u);
  const double frac = u - f;
  return frac > kIndexSlack && frac < 1.0 - kIndexSlack ? f + 1 : -1;
}

bool valid_grid(const GridView& g) {
  return g.certainty != nullptr && g.width > 0 && g.height > 0 && g.resolution_m > 0.0 &&
         std::isfinite(g.resolution_m);
}

/// Cell index of world coordinate `v` along an axis, clamped into int range (outside stays
/// outside, contains() rejects it).
int cell_index(double v, double origin, double res) {
  const double f = std::floor((v - origin) / res);
  if (!(f > -1e9)) return -1;  // also NaN
  if (f > 1e9) return std::numeric_limits<int>::max() / 2;
  return static_cast<int>(f);
}

/// Certainty of the cell holding world point (x, y). Outside the mapped area we trust the lidar
/// (1), as with an empty grid; non-finite cells count as unknown (0).
double grid_certainty(const GridView& g, double x, double y) {
  const int ix = cell_index(x, g.origin_x_m, g.resolution_m);
  const int iy = cell_index(y, g.origin_y_m, g.resolution_m);
  if (!g.contains(ix, iy)) return 1.0;
  const float c = g.at(ix, iy);
  return std::isfinite(c) ? std::clamp(static_cast<double>(c), 0.0, 1.0) : 0.0;
}

}  // namespace

const char* to_string(VfhVariant v) { return enum_name(kVfhVariantNames, v, "unknown"); }

std::optional<VfhVariant> parse_vfh_variant(const std::string& s) {
  return enum_parse(kVfhVariantNames, s);
}

std::vector<std::string> VfhParams::validate() const {
  auto e = check_params<VfhParams>(*this, kVfhFields, kVfhOrders);
  const bool window_in_range = window_cells >= 0 && window_cells <= kMaxWindowCells;
  if (window_in_range && !vfh_window_cells_ok(window_cells))
    e.push_back(std::string("window_cells ") + kVfhWindowCellsRule);
  return e;
}

double VfhParams::paper_threshold_value() const {
  if (paper_threshold > 0.0) return paper_threshold;
  // Our default for M (Step 3): with b = 1 a sector is blocked when a fully certain obstacle
  // (c_v = 1) is closer than half the lidar range, i.e. M = D_max² − (D_max/2)² = 0.75·D_max².
  return 0.75 * distance_max_m * distance_max_m;
}

std::vector<double> vfh_sector_angles(int sectors) {
  std::vector<double> m;
  if (sectors < 1) return m;
  m.resize(static_cast<std::size_t>(sectors));
  if (sectors == 1) {
    m[0] = 0.0;
    return m;
  }
  // MATLAB rule 6: m_k = (2k − (N−1))·(d/(N−1)), d = π − π/N: the step d/(N−1) first, then
  // times the odd integer, in the order of the symmetric linspace that MATLAB Coder generates
  // (the generated C the 180-sector golden cases come from). Both ends are exactly ∓d and m is
  // symmetric. The order decides the last bit, and a reading on a midpoint compares against it:
  // d·((2k − (N−1))/(N−1)) fails the first two steps of matlab-n180-extra.jsonl.
  const double n = static_cast<double>(sectors);
  const double d = kPi - kPi / n;
  const double n1 = n - 1.0;
  for (int k = 0; k < sectors; ++k) {
    m[static_cast<std::size_t>(k)] = (2.0 * k - n1) * (d / n1);
  }
  if (sectors % 2 == 1) m[static_cast<std::size_t>(sectors / 2)] = 0.0;
  m.front() = -d;
  m.back() = d;
  return m;
}

Vfh::Vfh(const VfhParams& params) : params_(params) {
  const auto errors = params_.validate();
  if (!errors.empty()) {
    std::string msg = "invalid VfhParams:";
    for (const auto& s : errors) msg += " " + s + ";";
    throw std::invalid_argument(msg);
  }
  sector_angles_ = vfh_sector_angles(params_.sectors);
  const double n1 = static_cast<double>(params_.sectors - 1);
  half_span_ = sector_angles_.back();
  index_scale_ = 0.5 * n1;
  index_per_rad_ = index_scale_ / half_span_;
  angular_difference_ = std::abs(matlab_wrap_to_pi(sector_angles_[1] - sector_angles_[0]));
  asin_max_ = std::asin(1.0 - kEps);  // MATLAB rule 7: γ = asin(min((R + d_s)/r, 1 − eps))
  reset();
}

void Vfh::reset() {
  previous_binary_.assign(static_cast<std::size_t>(params_.sectors), 0);
  previous_direction_ = 0.0;
}

void Vfh::step(const VfhInput& in, VfhResult& out) {
  const auto n = static_cast<std::size_t>(params_.sectors);
  out.polar.assign(n, 0.0);
  out.binary.assign(n, 0);
  out.masked.assign(n, 0);
  switch (params_.variant) {
    case VfhVariant::matlab:
      step_matlab(in, out);
      break;
    case VfhVariant::paper:
      step_paper(in, out);
      break;
    case VfhVariant::classic:
      step_classic(in, out);
      break;
  }
  previous_binary_.assign(out.binary.begin(), out.binary.end());
  previous_direction_ = out.steering_rad.value_or(0.0);  // MATLAB rule 1: none free → 0 again
}

// ---------------------------------------------------------------------------------------------
// Shared pieces

int Vfh::first_sector_at_or_above(double x) const {
  const int n = params_.sectors;
  // Invert m_k ≈ (2k − (N−1))·d/(N−1): u = x·index_per_rad_ + index_scale_ is x's position in
  // index units. Clear of every integer the answer is ⌊u⌋ + 1; otherwise the guess is settled on
  // the exact comparison, so the answer is always that of a linear scan with `m_k >= x`.
  const double u = x * index_per_rad_ + index_scale_;
  if (const int clear = clear_sector_bound(u, n); clear >= 0) return clear;
  int k = !(u > -1.0) ? 0 : u >= n ? n : static_cast<int>(u) + 1;  // NaN → 0, no UB
  const double* m = sector_angles_.data();
  while (k > 0 && m[k - 1] >= x) --k;
  while (k < n && m[k] < x) ++k;
  return k;
}

int Vfh::first_sector_above(double x) const {
  const int n = params_.sectors;
  const double u = x * index_per_rad_ + index_scale_;  // as in first_sector_at_or_above
  if (const int clear = clear_sector_bound(u, n); clear >= 0) return clear;
  int k = !(u > -1.0) ? 0 : u >= n ? n : static_cast<int>(u) + 1;  // NaN → 0, no UB
  const double* m = sector_angles_.data();
  while (k > 0 && m[k - 1] > x) --k;
  while (k < n && m[k] <= x) ++k;
  return k;
}

void Vfh::keep_readings(const VfhInput& in) {
  // MATLAB rule 2-3: keep dmin ≤ r ≤ dmax (NaN fails both), angles wrapped to [−π, π].
  const std::size_t count = std::min(in.ranges.size(), in.angles.size());
  scratch_r_.resize(count);
  scratch_t_.resize(count);
  std::size_t kept = 0;
  const double dmin = params_.distance_min_m, dmax = params_.distance_max_m;
  for (std::size_t j = 0; j < count; ++j) {
    const double r = in.ranges[j];
    const double a = in.angles[j];
    if (!(r >= dmin && r <= dmax) || !std::isfinite(a)) continue;
    scratch_r_[kept] = r;
    scratch_t_[kept] = matlab_wrap_to_pi(a);
    ++kept;
  }
  kept_ = kept;
}

void Vfh::turning_mask(VfhResult& out) const {
  // MATLAB rule 9 / Ulrich-Borenstein eq. (8)-(11) as MATLAB codes them: a kept reading blocks the
  // right (θ ≤ 0) or left (θ ≥ 0) turning circle if it lies strictly inside r_min + R + d_s of
  // that circle's centre (0, ∓r_min); φ_R is the last blocking reading on the right in input
  // order, φ_L the first on the left.
  const double rmin = params_.min_turning_radius_m;
  const double limit = rmin + params_.robot_radius_m + params_.safety_distance_m;
  // d ≥ |r − r_min| (triangle inequality): farther readings cannot block, skip their sin().
  const double reach = limit + rmin + 1e-9 * (1.0 + limit + rmin);
  bool have_r = false, have_l = false;
  double phi_r = 0.0, phi_l = 0.0;
  for (std::size_t j = 0; j < kept_; ++j) {
    const double r = scratch_r_[j];
    if (r >= reach) continue;
    const double t = scratch_t_[j];
    const double s = std::sin(t);
    const double base = r * r + rmin * rmin;
    const double cross_term = 2.0 * r * rmin * s;
    if (t <= 0.0 && std::sqrt(base + cross_term) < limit) {
      have_r = true;
      phi_r = t;
    }
    if (t >= 0.0 && !have_l && std::sqrt(base - cross_term) < limit) {
      have_l = true;
      phi_l = t;
    }
  }
  const auto& m = sector_angles_;
  const std::size_t n = m.size();
  if (!have_r)
    phi_r = m[0];
  else if (phi_r <= m[0])
    phi_r = m[1];
  if (!have_l)
    phi_l = m[n - 1];
  else if (phi_l >= m[n - 1])
    phi_l = m[n - 2];
  // m is strictly increasing: m_k < φ_R holds exactly for k < k_r and m_k > φ_L for k ≥ k_l.
  const auto k_r = static_cast<std::size_t>(first_sector_at_or_above(phi_r));
  const auto k_l = std::max(k_r, static_cast<std::size_t>(first_sector_above(phi_l)));
  std::fill_n(out.masked.begin(), k_r, std::uint8_t{1});
  std::copy(out.binary.begin() + static_cast<std::ptrdiff_t>(k_r),
            out.binary.begin() + static_cast<std::ptrdiff_t>(k_l),
            out.masked.begin() + static_cast<std::ptrdiff_t>(k_r));
  std::fill(out.masked.begin() + static_cast<std::ptrdiff_t>(k_l), out.masked.end(),
            std::uint8_t{1});
}

void Vfh::hysteresis(VfhResult& out) const {
  // U&B eq. (7), MATLAB rule 8: strict thresholds, values in between keep the previous state.
  const double lo = params_.threshold_low, hi = params_.threshold_high;
  for (std::size_t k = 0; k < out.polar.size(); ++k) {
    const double h = out.polar[k];
    // Branch-free form of: > hi → 1, < lo → 0, else the previous value (0 or 1).
    out.binary[k] = static_cast<std::uint8_t>((h > hi) | (!(h < lo) & (previous_binary_[k] != 0)));
  }
}

double Vfh::cost(double c, double target) const {
  // Paper Step 4 / U&B eq. (15): C = μ1·|Δ(c, goal)| + μ2·|Δ(c, current)| + μ3·|Δ(c, previous)|,
  // current direction = 0 in the robot frame.
  return params_.target_weight * abs_angdiff(c, target) +
         params_.current_weight * abs_angdiff(c, 0.0) +
         params_.previous_weight * abs_angdiff(c, previous_direction_);
}

// ---------------------------------------------------------------------------------------------
// matlab: controllerVFH

void Vfh::step_matlab(const VfhInput& in, VfhResult& out) {
  keep_readings(in);
  const double dmax = params_.distance_max_m;
  const double enlarge = params_.robot_radius_m + params_.safety_distance_m;
  const auto& m = sector_angles_;
  const int n = params_.sectors;

  if (enlarge == 0.0) {
    // MATLAB rule 7: with no enlargement readings are binned, m_k ≤ θ < m_{k+1}, θ = m_N → last.
    for (std::size_t j = 0; j < kept_; ++j) {
      const double t = scratch_t_[j];
      if (t < m[0] || t > m[static_cast<std::size_t>(n - 1)]) continue;
      const int k = std::min(first_sector_above(t) - 1, n - 1);
      out.polar[static_cast<std::size_t>(k)] += dmax - scratch_r_[j];
    }
  } else if (kept_ != 3) {
    // MATLAB rule 5: with exactly 3 readings MATLAB's cross() works along the wrong dimension and
    // the density stays zero; hence the `kept_ != 3`.
    // Eq. (4)-(6) of U&B as MATLAB codes them: weight a − b·r with a = dmax, b = 1, spread over
    // every sector whose midpoint lies in [θ − γ, θ + γ], γ = asin(min((R + d_s)/r, 1 − eps)),
    // inclusive and on the circle: MATLAB's cross-product test wraps around ±π (the golden cases
    // near ±π need it). The covered sectors are one index range (two when it wraps), found by
    // index arithmetic and settled with the exact comparisons, O(covered) per reading.
    // Most spans lie inside [−π, π] with both ends clear of every midpoint: their index range
    // comes straight from clear_sector_bound, the rest go through add_circular's comparisons.
    double* p = out.polar.data();
    for (std::size_t j = 0; j < kept_; ++j) {
      const double r = scratch_r_[j];
      const double t = scratch_t_[j];
      const double s = enlarge / r;
      const double g = s >= 1.0 ? asin_max_ : std::asin(s);
      const double w = dmax - r;
      const double lo = t - g, hi = t + g;
      const int k0 = clear_sector_bound(lo * index_per_rad_ + index_scale_, n);
      const int k1 = clear_sector_bound(hi * index_per_rad_ + index_scale_, n);
      if (k0 >= 0 && k1 >= 0 && lo >= -kPi && hi <= kPi) {
        for (int k = k0; k < k1; ++k) p[k] += w;
      } else {
        add_circular(lo, hi, w, out);
      }
    }
  }

  hysteresis(out);
  turning_mask(out);
  out.steering_rad = select_matlab(pipeline_target(in.target_rad), out);
}

std::optional<double> Vfh::select_matlab(double target, const VfhResult& out) {
  const auto& m = sector_angles_;
  const std::size_t n = m.size();
  const double narrow = params_.narrow_opening_rad;
  candidates_.clear();
  // MATLAB rule 10: valleys are runs of free masked sectors on the linear index, no merge at ±π.
  std::size_t k = 0;
  bool any_free = false;
  narrow_.clear();
  wide_right_.clear();
  while (k < n) {
    if (out.masked[k] != 0) {
      ++k;
      continue;
    }
    const std::size_t a = k;
    while (k < n && out.masked[k] == 0) ++k;
    const std::size_t b = k - 1;
    any_free = true;
    const double size = angular_difference_ * static_cast<double>(b - a);
    if (size < narrow) {
      // nav.algs.internal.bisectAngles: θ1 − (θ1 − θ2)/2, wrapped.
      narrow_.push_back(matlab_wrap_to_pi(m[a] - (m[a] - m[b]) / 2.0));
    } else {
      candidates_.push_back(m[a] + narrow / 2.0);
      wide_right_.push_back(m[b] - narrow / 2.0);
    }
  }
  if (!any_free) return std::nullopt;
  // Candidate order as MATLAB builds it (only matters for exactly equal angles).
  candidates_.insert(candidates_.end(), wide_right_.begin(), wide_right_.end());
  wide_right_.clear();
  candidates_.insert(candidates_.end(), narrow_.begin(), narrow_.end());
  candidates_.push_back(target);
  candidates_.push_back(0.0);
  candidates_.push_back(previous_direction_);

  const double total_weight =
      params_.target_weight + params_.current_weight + params_.previous_weight;
  bool found = false;
  double best_cost = 0.0;
  // First pass: costs of free candidates; keep them in place (free ones flagged by NaN-free cost).
  costs_.resize(candidates_.size());
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    const double c = candidates_[i];
    if (!direction_free_matlab(c, out)) {
      costs_[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    // MATLAB scales the sum by totalWeight/3; kept so that its sqrt(eps) tie tolerance means the
    // same thing here.
    const double cv = cost(c, target) / 3.0 * total_weight;
    costs_[i] = cv;
    if (!found || cv < best_cost) best_cost = cv;
    found = true;
  }
  if (!found) return std::nullopt;
  return smallest_within(best_cost, kMatlabTolerance);
}

double Vfh::smallest_within(double best_cost, double tolerance) const {
  // Costs within `tolerance` of the minimum tie; the smallest angle wins (MATLAB rule 11).
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    if (std::isnan(costs_[i])) continue;
    if (costs_[i] - best_cost < tolerance) best = std::min(best, candidates_[i]);
  }
  return best;
}

bool Vfh::direction_free_matlab(double c, const VfhResult& out) const {
  // MATLAB rule 10: the candidate's nearest sector(s) — all within sqrt(eps) of the minimum
  // distance, searching around ±π — must be free. Only the sectors next to the linear nearest one
  // and the two end sectors (neighbours across ±π) can be nearest.
  const int n = params_.sectors;
  const auto& m = sector_angles_;
  int k0 = first_sector_at_or_above(c);
  int idx[5] = {k0 - 1, k0, k0 + 1, 0, n - 1};
  double dist[5];
  double dmin = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 5; ++i) {
    if (idx[i] < 0 || idx[i] >= n) {
      idx[i] = -1;
      continue;
    }
    dist[i] = abs_angdiff(m[static_cast<std::size_t>(idx[i])], c);
    dmin = std::min(dmin, dist[i]);
  }
  if (!std::isfinite(dmin)) return false;
  for (int i = 0; i < 5; ++i) {
    if (idx[i] < 0) continue;
    if (dist[i] - dmin < kMatlabTolerance && out.masked[static_cast<std::size_t>(idx[i])] != 0)
      return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// paper: Steps 1-4 of §4.3

void Vfh::step_paper(const VfhInput& in, VfhResult& out) {
  keep_readings(in);
  const int n = params_.sectors;
  const auto un = static_cast<std::size_t>(n);
  const double f = kTwoPi / n;  // Step 1: sector width 360°/n
  paper_dist_.assign(un, std::numeric_limits<double>::infinity());
  paper_reading_.assign(un, -1);
  // Step 1: l = round(α/f), α ∈ [0, 2π); D_l = the sector's minimum range.
  for (std::size_t j = 0; j < kept_; ++j) {
    const double alpha = wrap_two_pi(scratch_t_[j]);
    // round(α/f) with α/f ∈ [0, N]: std::lround without its library call (same halves away
    // from zero); α just below 2π rounds to sector N ≡ 0.
    const double x = alpha / f;
    int l = static_cast<int>(x);
    if (x - l >= 0.5) ++l;
    if (l >= n) l -= n;
    const auto ul = static_cast<std::size_t>(l);
    if (scratch_r_[j] < paper_dist_[ul]) {
      paper_dist_[ul] = scratch_r_[j];
      paper_reading_[ul] = static_cast<long>(j);
    }
  }
  // Step 2: m_l = c_v²(a − b·D_l²), b = 1, a = b·D_max² (our choice of b; a follows).
  const double dmax = params_.distance_max_m;
  const double a = dmax * dmax;
  const double threshold = params_.paper_threshold_value();
  const bool grid_ok = valid_grid(in.grid);
  const int shift = n / 2;  // paper sector l → output index (l + ⌊N/2⌋) mod N, see docs
  for (int l = 0; l < n; ++l) {
    const auto ul = static_cast<std::size_t>(l);
    if (paper_reading_[ul] < 0) continue;  // no obstacle seen: m_l = 0
    const auto k = static_cast<std::size_t>(l + shift < n ? l + shift : l + shift - n);
    const auto j = static_cast<std::size_t>(paper_reading_[ul]);
    const double d = paper_dist_[ul];
    double cv = 1.0;
    if (grid_ok) {
      // c_v: certainty of the grid cell holding the obstacle point pose + D_l·(beam direction).
      // A return lies on the obstacle's surface, i.e. on a cell border more often than not:
      // read the cell at the end point and the one half a cell further along the beam, and
      // take the larger certainty.
      const double t = in.pose.theta + scratch_t_[j];
      const double ux = std::cos(t), uy = std::sin(t);
      const double wx = in.pose.x + d * ux, wy = in.pose.y + d * uy;
      const double ex = 0.5 * in.grid.resolution_m * ux, ey = 0.5 * in.grid.resolution_m * uy;
      cv = grid_certainty(in.grid, wx, wy);  // ≤ 1: at 1 the second cell cannot raise it
      if (cv < 1.0) cv = std::max(cv, grid_certainty(in.grid, wx + ex, wy + ey));
    }
    const double ml = cv * cv * (a - d * d);
    out.polar[k] = ml;
    out.binary[k] = ml > threshold ? 1 : 0;  // Step 3
  }
  turning_mask(out);
  // Step 4: minimum cost over the free sectors' centres l·f; ties to the smallest angle.
  const double target = pipeline_target(in.target_rad);
  candidates_.clear();
  costs_.clear();
  double best_cost = std::numeric_limits<double>::infinity();
  for (int l = 0; l < n; ++l) {
    const auto k = static_cast<std::size_t>(l + shift < n ? l + shift : l + shift - n);
    if (out.masked[k] != 0) continue;
    const double c = paper_sector_centre(l);
    candidates_.push_back(c);
    costs_.push_back(cost(c, target));
    best_cost = std::min(best_cost, costs_.back());
  }
  if (candidates_.empty()) {
    out.steering_rad = std::nullopt;
    return;
  }
  out.steering_rad = smallest_within(best_cost, kCostTieTolerance);
}

double Vfh::paper_sector_centre(int l) const {
  const int n = params_.sectors;
  const double f = kTwoPi / n;
  // Centre l·f, expressed in (−π, π] like every other direction we return.
  return 2 * l <= n ? l * f : (l - n) * f;
}

// ---------------------------------------------------------------------------------------------
// classic: Ulrich & Borenstein 1998 on the active window

void Vfh::step_classic(const VfhInput& in, VfhResult& out) {
  const GridView& g = in.grid;
  const int n = params_.sectors;
  const auto& m = sector_angles_;
  const double rs = params_.robot_radius_m + params_.safety_distance_m;
  const double rmin = params_.min_turning_radius_m;
  const double limit = rmin + rs;
  double phi_r = -kPi, phi_l = kPi;  // U&B: both limits start at the backward direction

  if (valid_grid(g)) {
    const double res = g.resolution_m;
    const int half = params_.window_cells > 0
                         ? params_.window_cells / 2
                         : static_cast<int>(std::lround(params_.distance_max_m / res));
    // U&B eq. (2): a − b·d_max² = 1 with d_max the window half-width; we take a = 2, so
    // m_ij = c²·(2 − d²/d_max²) ∈ [c², 2c²], dimensionless (see docs for why).
    const double dwin = half * res;
    const double b = 1.0 / (dwin * dwin);
    const double a = 1.0 + b * dwin * dwin;
    const int cx = cell_index(in.pose.x, g.origin_x_m, res);
    const int cy = cell_index(in.pose.y, g.origin_y_m, res);
    const double ct = std::cos(in.pose.theta), st = std::sin(in.pose.theta);
    const int x0 = std::max(cx - half, 0), x1 = std::min(cx + half, g.width - 1);
    const int y0 = std::max(cy - half, 0), y1 = std::min(cy + half, g.height - 1);
    for (int iy = y0; iy <= y1; ++iy) {
      for (int ix = x0; ix <= x1; ++ix) {
        const float cf = g.at(ix, iy);
        if (!(cf > 0.0f)) continue;
        const double c = std::min(static_cast<double>(cf), 1.0);
        const double wx = g.origin_x_m + (ix + 0.5) * res - in.pose.x;
        const double wy = g.origin_y_m + (iy + 0.5) * res - in.pose.y;
        const double d = std::hypot(wx, wy);
        if (d > dwin || d <= 0.0) continue;  // circular window; the vehicle's own point
        // Robot-frame coordinates of the cell centre.
        const double xr = ct * wx + st * wy;
        const double yr = -st * wx + ct * wy;
        const double beta = std::atan2(yr, xr);      // eq. (1)
        const double mij = c * c * (a - b * d * d);  // eq. (2)
        const double s = rs / d;
        const double gamma = s >= 1.0 ? asin_max_ : std::asin(s);  // eq. (4)
        add_circular(beta - gamma, beta + gamma, mij, out);        // eq. (5)-(6)
        if (c > kClassicOccupied) {
          // eq. (8)-(10): occupied cells inside a turning circle (centres (0, ∓r_min)) plus r_s.
          if (beta <= 0.0 && std::hypot(xr, yr + rmin) < limit) phi_r = std::max(phi_r, beta);
          if (beta >= 0.0 && std::hypot(xr, yr - rmin) < limit) phi_l = std::min(phi_l, beta);
        }
      }
    }
  }
  hysteresis(out);               // eq. (7)
  for (int k = 0; k < n; ++k) {  // eq. (11)
    const auto uk = static_cast<std::size_t>(k);
    out.masked[uk] = (out.binary[uk] != 0 || m[uk] < phi_r || m[uk] > phi_l) ? 1 : 0;
  }
  out.steering_rad = select_classic(pipeline_target(in.target_rad), out);
}

void Vfh::add_circular(double lo, double hi, double w, VfhResult& out) const {
  // Adds w to every sector with midpoint in [lo, hi] on the circle (lo ≤ hi, hi − lo < 2π).
  double* p = out.polar.data();
  auto add_range = [&](double a, double b) {
    const int k0 = first_sector_at_or_above(a);
    const int k1 = first_sector_above(b);
    for (int k = k0; k < k1; ++k) p[k] += w;
  };
  add_range(lo, hi);
  if (lo < -kPi) add_range(lo + kTwoPi, kPi);
  if (hi > kPi) add_range(-kPi, hi - kTwoPi);
}

std::optional<double> Vfh::select_classic(double target, const VfhResult& out) {
  const int n = params_.sectors;
  const auto& m = sector_angles_;
  const double f = kTwoPi / n;
  const double smax = params_.narrow_opening_rad;
  int blocked_at = -1;
  for (int k = 0; k < n; ++k) {
    if (out.masked[static_cast<std::size_t>(k)] != 0) {
      blocked_at = k;
      break;
    }
  }
  candidates_.clear();
  if (blocked_at < 0) {
    candidates_.push_back(target);  // the whole circle is one valley: go straight to the target
  } else {
    // Valleys on the circle (U&B do not cut at ±π): walk once around from a blocked sector.
    int k = 0;
    while (k < n) {
      const int idx = (blocked_at + 1 + k) % n;
      if (out.masked[static_cast<std::size_t>(idx)] != 0) {
        ++k;
        continue;
      }
      const int start = idx;
      int len = 0;
      while (k < n && out.masked[static_cast<std::size_t>((blocked_at + 1 + k) % n)] == 0) {
        ++len;
        ++k;
      }
      const double first = m[static_cast<std::size_t>(start)];
      const double span = (len - 1) * f;  // first → last sector midpoint, counter-clockwise
      if (len * f > smax) {
        // Wide valley (more than s_max of free sectors): s_max/2 inside each border, and the
        // target when it lies between those two.
        candidates_.push_back(wrap_angle(first + smax / 2.0));
        candidates_.push_back(wrap_angle(first + span - smax / 2.0));
        const double off = wrap_two_pi(target - first);
        if (off >= smax / 2.0 && off <= span - smax / 2.0) candidates_.push_back(target);
      } else {
        candidates_.push_back(wrap_angle(first + span / 2.0));  // narrow: the centre
      }
    }
  }
  if (candidates_.empty()) return std::nullopt;
  costs_.resize(candidates_.size());
  double best_cost = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < candidates_.size(); ++i) {
    costs_[i] = cost(candidates_[i], target);
    best_cost = std::min(best_cost, costs_[i]);
  }
  return smallest_within(best_cost, kCostTieTolerance);
}

}  // namespace agv
