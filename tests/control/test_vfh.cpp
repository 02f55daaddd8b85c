// VFH+ tests: the matlab variant against MATLAB's controllerVFH golden cases, the fast sector
// range search against a naive scan, and the paper / classic variants on small synthetic worlds.
#include "control/vfh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace agv {
namespace {

using nlohmann::json;

VfhParams params_from_golden(const json& c) {
  VfhParams p;
  p.variant = VfhVariant::matlab;
  p.sectors = c.at("sectors").get<int>();
  p.distance_min_m = c.at("distance_limits").at(0).get<double>();
  p.distance_max_m = c.at("distance_limits").at(1).get<double>();
  p.robot_radius_m = c.at("robot_radius").get<double>();
  p.safety_distance_m = c.at("safety_distance").get<double>();
  p.min_turning_radius_m = c.at("min_turning_radius").get<double>();
  p.target_weight = c.at("weights").at(0).get<double>();
  p.current_weight = c.at("weights").at(1).get<double>();
  p.previous_weight = c.at("weights").at(2).get<double>();
  p.threshold_low = c.at("thresholds").at(0).get<double>();
  p.threshold_high = c.at("thresholds").at(1).get<double>();
  p.narrow_opening_rad = c.at("narrow_opening").get<double>();
  return p;
}

std::vector<double> numbers(const json& a) {
  std::vector<double> v;
  v.reserve(a.size());
  for (const auto& x : a)
    v.push_back(x.is_null() ? std::numeric_limits<double>::quiet_NaN() : x.get<double>());
  return v;
}

TEST(VfhGolden, MatlabVariantMatchesEveryGoldenStep) {
  int cases = 0, steps = 0, failures = 0;
  constexpr int kMaxReported = 20;
  for (const char* name : {"matlab-n180.jsonl", "matlab-n360.jsonl", "matlab-n180-extra.jsonl"}) {
    const std::string path = std::string(AGV_TEST_DATA_DIR) + "/vfh-golden/" + name;
    std::ifstream f(path);
    ASSERT_TRUE(f.good()) << "cannot open " << path;
    std::string line;
    while (std::getline(f, line)) {
      if (line.empty()) continue;
      const json c = json::parse(line);
      const std::string id = c.at("id").get<std::string>();
      Vfh vfh(params_from_golden(c.at("config")));
      ++cases;
      int s = 0;
      VfhResult r;
      for (const auto& st : c.at("steps")) {
        ++steps;
        const auto ranges = numbers(st.at("ranges"));
        const auto angles = numbers(st.at("angles"));
        VfhInput in;
        in.ranges = ranges;
        in.angles = angles;
        in.target_rad = st.at("target").get<double>();
        vfh.step(in, r);
        const json& e = st.at("expect");
        std::ostringstream why;
        if (e.at("steering").is_null()) {
          if (r.steering_rad) why << " steering " << *r.steering_rad << " expected null;";
        } else if (!r.steering_rad) {
          why << " steering null expected " << e.at("steering").get<double>() << ";";
        } else if (!(std::abs(*r.steering_rad - e.at("steering").get<double>()) <= 1e-9)) {
          why.precision(17);
          why << " steering " << *r.steering_rad << " expected " << e.at("steering").get<double>()
              << ";";
        }
        const auto polar = numbers(e.at("polar"));
        if (polar.size() != r.polar.size()) {
          why << " polar size " << r.polar.size() << " expected " << polar.size() << ";";
        } else {
          int bad = 0;
          for (std::size_t k = 0; k < polar.size(); ++k) {
            if (!(std::abs(polar[k] - r.polar[k]) <= 1e-9)) {
              if (bad++ < 3)
                why << " polar[" << k << "] " << r.polar[k] << " expected " << polar[k] << ";";
            }
          }
          if (bad > 3) why << " (" << bad << " polar values differ);";
        }
        for (const char* field : {"binary", "masked"}) {
          const auto& got = std::string(field) == "binary" ? r.binary : r.masked;
          const auto& want = e.at(field);
          if (want.size() != got.size()) {
            why << " " << field << " size;";
            continue;
          }
          int bad = 0;
          for (std::size_t k = 0; k < got.size(); ++k) {
            if (want[k].get<int>() != got[k]) {
              if (bad++ < 3) why << " " << field << "[" << k << "] " << int{got[k]} << ";";
            }
          }
          if (bad > 3) why << " (" << bad << " " << field << " values differ);";
        }
        if (!why.str().empty() && failures < kMaxReported) {
          ADD_FAILURE() << id << " step " << s << ":" << why.str();
        }
        if (!why.str().empty()) ++failures;
        ++s;
      }
    }
  }
  EXPECT_EQ(failures, 0) << "failing steps";
  EXPECT_EQ(cases, 255);
  EXPECT_EQ(steps, 858);
}

// ---------------------------------------------------------------------------------------------
// Pipeline pieces

TEST(Vfh, VariantNamesRoundTrip) {
  for (auto v : {VfhVariant::matlab, VfhVariant::paper, VfhVariant::classic}) {
    EXPECT_EQ(parse_vfh_variant(to_string(v)), v);
  }
  EXPECT_FALSE(parse_vfh_variant("MATLAB").has_value());
  EXPECT_FALSE(parse_vfh_variant("").has_value());
}

TEST(Vfh, ValidateNamesEveryBadField) {
  EXPECT_TRUE(VfhParams{}.validate().empty());
  VfhParams p;
  p.sectors = 1;
  p.distance_min_m = 5.0;  // > distance_max_m = 4
  p.robot_radius_m = -0.1;
  p.threshold_low = std::nan("");
  p.narrow_opening_rad = 0.0;
  p.window_cells = 4;  // even
  const auto e = p.validate();
  auto has = [&](const std::string& word) {
    for (const auto& s : e)
      if (s.find(word) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(has("sectors"));
  EXPECT_TRUE(has("distance_max_m must be > distance_min_m"));
  EXPECT_TRUE(has("robot_radius_m"));
  EXPECT_TRUE(has("threshold_low"));
  EXPECT_TRUE(has("narrow_opening_rad"));
  EXPECT_TRUE(has("window_cells"));
  EXPECT_THROW(Vfh{p}, std::invalid_argument);
}

TEST(Vfh, SectorMidpointsAreSymmetricWithExactEnds) {
  // MATLAB rule 6: m_0 = −(π − π/N), m_{N−1} = π − π/N, m_k = −m_{N−1−k} bit for bit.
  for (int n : {20, 180, 181, 360}) {
    const auto m = vfh_sector_angles(n);
    ASSERT_EQ(m.size(), static_cast<std::size_t>(n));
    EXPECT_EQ(m.front(), -(kPi - kPi / n));
    EXPECT_EQ(m.back(), kPi - kPi / n);
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(m[static_cast<std::size_t>(k)], -m[static_cast<std::size_t>(n - 1 - k)]);
      if (k > 0) {
        EXPECT_LT(m[static_cast<std::size_t>(k - 1)], m[static_cast<std::size_t>(k)]);
      }
    }
  }
  // 20 sectors: d = π − π/20 = 2.9845130209103035, m_10 = d·(1/19) = 0.15707963267948966.
  EXPECT_NEAR(vfh_sector_angles(20)[10], 0.15707963267948966, 1e-15);
}

// The matlab density by the naive definition: every reading against every sector, midpoint in
// [θ − γ, θ + γ] on the circle (the ±2π shifted copies of the interval), sums in reading order.
std::vector<double> naive_matlab_density(const VfhParams& p, const std::vector<double>& r,
                                         const std::vector<double>& t) {
  const auto m = vfh_sector_angles(p.sectors);
  std::vector<double> h(m.size(), 0.0);
  const double e = p.robot_radius_m + p.safety_distance_m;
  std::vector<std::size_t> kept;
  for (std::size_t j = 0; j < r.size(); ++j)
    if (r[j] >= p.distance_min_m && r[j] <= p.distance_max_m) kept.push_back(j);
  if (kept.size() == 3) return h;
  for (std::size_t j : kept) {
    const double s = e / r[j];
    const double g = std::asin(s >= 1.0 ? 1.0 - std::numeric_limits<double>::epsilon() : s);
    const double lo = t[j] - g, hi = t[j] + g;
    for (std::size_t k = 0; k < m.size(); ++k) {
      const bool in = (lo <= m[k] && m[k] <= hi) || (lo < -kPi && lo + 2 * kPi <= m[k]) ||
                      (hi > kPi && m[k] <= hi - 2 * kPi);
      if (in) h[k] += p.distance_max_m - r[j];
    }
  }
  return h;
}

TEST(Vfh, FastSectorRangesEqualTheNaiveScanBitForBit) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> range(0.0, 4.5), angle(-kPi, kPi);
  for (int n : {20, 180, 360, 361}) {
    VfhParams p;
    p.sectors = n;
    p.robot_radius_m = 0.3;
    const auto m = vfh_sector_angles(n);
    for (int trial = 0; trial < 20; ++trial) {
      std::vector<double> r, t;
      for (int j = 0; j < 200; ++j) {
        r.push_back(range(rng));
        // Every fourth reading sits exactly on a sector midpoint, on an end sector or at ±π,
        // where an off-by-one in the index arithmetic would show.
        const int kind = j % 8;
        t.push_back(kind == 0   ? m[static_cast<std::size_t>(j % n)]
                    : kind == 2 ? (j % 16 == 2 ? kPi : -kPi)
                    : kind == 4 ? m[static_cast<std::size_t>(n - 1)]
                                : angle(rng));
      }
      Vfh vfh(p);
      VfhInput in;
      in.ranges = r;
      in.angles = t;
      const auto got = vfh.step(in).polar;
      const auto want = naive_matlab_density(p, r, t);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t k = 0; k < got.size(); ++k) {
        ASSERT_EQ(got[k], want[k]) << "n=" << n << " trial " << trial << " sector " << k;
      }
    }
  }
}

TEST(Vfh, MatlabThreeReadingsGiveZeroDensity) {
  // MATLAB rule 5: exactly three kept readings → density all zero; four → not.
  VfhParams p;
  p.sectors = 36;
  p.robot_radius_m = 0.15;                                                  // R + d_s = 0.16
  std::vector<double> r = {1.0, 1.0, 1.0, 9.0}, t = {-0.1, 0.0, 0.1, 0.0};  // 9 m is filtered
  Vfh vfh(p);
  VfhInput in;
  in.ranges = r;
  in.angles = t;
  for (double h : vfh.step(in).polar) EXPECT_EQ(h, 0.0);
  r[3] = 1.0;
  // Four readings at 1 m, weight 4 − 1 = 3 each, γ = asin(0.16) = 0.16069 rad. Sector 18
  // (midpoint +5° = 0.08727) is covered by θ = 0, 0, 0.1 but not −0.1 (−0.1 + γ = 0.0607): 9.
  // Sector 16 (−15° = −0.26180) lies just outside −0.1 − γ = −0.26069: 0.
  const auto h = vfh.step(in).polar;
  EXPECT_DOUBLE_EQ(h[18], 9.0);
  EXPECT_DOUBLE_EQ(h[17], 9.0);
  EXPECT_EQ(h[16], 0.0);
}

TEST(Vfh, MatlabHysteresisKeepsSectorsBetweenThresholds) {
  // One reading exactly on the midpoint of sector 18 (of 36), so it covers that sector whatever
  // γ is; the sector's density is then dmax − r = 4 − r. Thresholds [1, 2].
  VfhParams p;
  p.sectors = 36;
  p.threshold_low = 1.0;
  p.threshold_high = 2.0;
  Vfh vfh(p);
  const std::size_t k = 18;
  std::vector<double> r = {0.0}, t = {vfh.sector_angles()[k]};
  VfhInput in;
  in.ranges = r;
  in.angles = t;
  auto binary_at = [&](double range) {
    r[0] = range;
    const auto out = vfh.step(in);
    EXPECT_DOUBLE_EQ(out.polar[k], 4.0 - range);
    return int{out.binary[k]};
  };
  EXPECT_EQ(binary_at(2.5), 0);  // 1.5: between, fresh object starts free
  EXPECT_EQ(binary_at(1.5), 1);  // 2.5 > 2: blocked
  EXPECT_EQ(binary_at(2.5), 1);  // 1.5: between, stays blocked
  EXPECT_EQ(binary_at(3.5), 0);  // 0.5 < 1: free
  EXPECT_EQ(binary_at(2.5), 0);  // between, stays free
  vfh.step(in);
  r[0] = 1.5;
  vfh.step(in);
  vfh.reset();  // reset forgets the blocked state
  EXPECT_EQ(binary_at(2.5), 0);
}

// ---------------------------------------------------------------------------------------------
// Synthetic worlds for the grid variants

/// A square certainty grid centred on the world origin, 0.05 m cells.
struct TestGrid {
  std::vector<float> cells;
  GridView view;
  explicit TestGrid(double half_m = 5.0, double res = 0.05) {
    const int w = static_cast<int>(std::lround(2.0 * half_m / res));
    cells.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(w), 0.0f);
    view.resolution_m = res;
    view.origin_x_m = -half_m;
    view.origin_y_m = -half_m;
    view.width = w;
    view.height = w;
    view.certainty = cells.data();
  }
  float& at(int ix, int iy) { return cells[static_cast<std::size_t>(iy * view.width + ix)]; }
  template <class Inside>
  void fill(Inside inside, float c) {
    for (int iy = 0; iy < view.height; ++iy)
      for (int ix = 0; ix < view.width; ++ix) {
        const double x = view.origin_x_m + (ix + 0.5) * view.resolution_m;
        const double y = view.origin_y_m + (iy + 0.5) * view.resolution_m;
        if (inside(x, y)) at(ix, iy) = c;
      }
  }
  void box(double x0, double x1, double y0, double y1, float c) {
    fill([&](double x, double y) { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }, c);
  }
  /// Lidar scan by marching each beam until a cell with c > 0 (NaN = no return within 4 m).
  void scan(const Pose2& pose, int beams, std::vector<double>& ranges,
            std::vector<double>& angles) const {
    ranges.clear();
    angles.clear();
    const double f = 2.0 * kPi / beams;
    for (int j = 0; j < beams; ++j) {
      const double t = (j - beams / 2) * f;  // beam beams/2 points exactly ahead
      double hit = std::nan("");
      for (double r = 0.0; r <= 4.0; r += 0.001) {
        const double x = pose.x + r * std::cos(pose.theta + t);
        const double y = pose.y + r * std::sin(pose.theta + t);
        const int ix = static_cast<int>(std::floor((x - view.origin_x_m) / view.resolution_m));
        const int iy = static_cast<int>(std::floor((y - view.origin_y_m) / view.resolution_m));
        if (view.contains(ix, iy) && view.at(ix, iy) > 0.0f) {
          hit = r;
          break;
        }
      }
      ranges.push_back(hit);
      angles.push_back(t);
    }
  }
};

/// A 360-beam scan of a TestGrid from `pose` and the VFH+ input that reads it and the grid. Not
/// copied: the input's spans point into the scan.
struct GridScan {
  std::vector<double> ranges, angles;
  VfhInput in;
  GridScan(const TestGrid& g, const Pose2& pose) {
    g.scan(pose, 360, ranges, angles);
    in.ranges = ranges;
    in.angles = angles;
    in.pose = pose;
    in.grid = g.view;
  }
  GridScan(const GridScan&) = delete;
  GridScan& operator=(const GridScan&) = delete;
};

VfhParams grid_params(VfhVariant v) {
  VfhParams p;  // 360 sectors, D_max 4 m, R + d_s = 0.16 m, r_min 0.1 m, μ = 7, 2, 2
  p.variant = v;
  return p;
}

// The output index that holds paper sector l (centre l·f): (l + N/2) mod N (docs/algorithms.md,
// VFH+).
std::size_t paper_index(int l, int n) { return static_cast<std::size_t>((l + n / 2) % n); }

TEST(VfhPaper, FreeSpaceSteersAtTheTargetSector) {
  Vfh vfh(grid_params(VfhVariant::paper));
  std::vector<double> r(360, std::nan("")), t(360);
  for (int j = 0; j < 360; ++j) t[static_cast<std::size_t>(j)] = (j - 180) * 2.0 * kPi / 360;
  VfhInput in;
  in.ranges = r;
  in.angles = t;
  in.target_rad = 0.0;
  auto out = vfh.step(in);
  ASSERT_TRUE(out.steering_rad);
  EXPECT_EQ(*out.steering_rad, 0.0);  // sector 0 is centred on 0: cost 0
  for (double h : out.polar) EXPECT_EQ(h, 0.0);
  // Target 0.3 rad lies between centres 17° and 18°: C(17°) = 7·0.00329 + 4·0.29671 = 1.2099,
  // C(18°) = 7·0.01416 + 4·0.31416 = 1.3558 (previous direction 0): 17° wins.
  in.target_rad = 0.3;
  vfh.reset();
  out = vfh.step(in);
  ASSERT_TRUE(out.steering_rad);
  EXPECT_DOUBLE_EQ(*out.steering_rad, 17 * (2.0 * kPi / 360));
}

TEST(VfhPaper, DensityIsCertaintySquaredTimesDistanceTerm) {
  // One return 1 m away at +90°, empty grid (c_v = 1): l = round(90°/1°) = 90 → output index
  // 270, whose MATLAB midpoint 90.5° contains the centre 90°. m = 1·(4² − 1²) = 15 > M = 12.
  const VfhParams p = grid_params(VfhVariant::paper);
  EXPECT_DOUBLE_EQ(p.paper_threshold_value(), 12.0);
  Vfh vfh(p);
  std::vector<double> r = {1.0}, t = {kPi / 2};
  VfhInput in;
  in.ranges = r;
  in.angles = t;
  const auto out = vfh.step(in);
  const std::size_t k = paper_index(90, 360);
  EXPECT_EQ(k, 270u);
  // With N even the paper centre sits on the lower border of the output sector (90° = 90.5° − ½°).
  EXPECT_NEAR(vfh.sector_angles()[k], kPi / 2 + kPi / 360, 1e-12);
  for (std::size_t i = 0; i < out.polar.size(); ++i) {
    EXPECT_EQ(out.polar[i], i == k ? 15.0 : 0.0) << i;
    EXPECT_EQ(out.binary[i], i == k ? 1 : 0) << i;
  }
}

TEST(VfhPaper, ObstacleDeadAheadDeviatesToAFreeSide) {
  TestGrid g;
  g.box(1.0, 1.3, -0.4, 0.4, 1.0f);
  GridScan scan(g, Pose2{0.0, 0.0, 0.0});
  const std::vector<double>& r = scan.ranges;
  Vfh vfh(grid_params(VfhVariant::paper));
  const auto out = vfh.step(scan.in);
  // Straight ahead the box face is 1 m away: m = 1²·(16 − D²) with D the beam's range ≈ 1.
  EXPECT_DOUBLE_EQ(out.polar[paper_index(0, 360)], 16.0 - r[180] * r[180]);
  EXPECT_NEAR(out.polar[paper_index(0, 360)], 15.0, 0.01);
  ASSERT_TRUE(out.steering_rad);
  const double s = *out.steering_rad;
  EXPECT_GT(std::abs(s), std::atan2(0.4, 1.0));  // outside the box's angular span
  EXPECT_LT(std::abs(s), 0.6);                   // the nearest free side, not a detour
  // The same scene seen from a half-certain map: m = 0.25·(16 − D²) ≈ 3.75 < 12, all free.
  TestGrid half;
  half.box(1.0, 1.3, -0.4, 0.4, 0.5f);
  scan.in.grid = half.view;
  vfh.reset();
  const auto out2 = vfh.step(scan.in);
  EXPECT_DOUBLE_EQ(out2.polar[paper_index(0, 360)], 0.25 * (16.0 - r[180] * r[180]));
  ASSERT_TRUE(out2.steering_rad);
  EXPECT_EQ(*out2.steering_rad, 0.0);
}

TEST(VfhPaper, ReadsTheGridInTheWorldFrame) {
  // The vehicle at (2, −1) facing +y; the box 1 m ahead of it in its own frame.
  TestGrid g;
  g.box(1.6, 2.4, 0.0, 0.3, 1.0f);
  GridScan scan(g, Pose2{2.0, -1.0, kPi / 2});
  const std::vector<double>& r = scan.ranges;
  EXPECT_NEAR(r[180], 1.0, 0.002);
  Vfh vfh(grid_params(VfhVariant::paper));
  const auto out = vfh.step(scan.in);
  EXPECT_DOUBLE_EQ(out.polar[paper_index(0, 360)], 16.0 - r[180] * r[180]);  // c_v = 1 found
  ASSERT_TRUE(out.steering_rad);
  EXPECT_GT(std::abs(*out.steering_rad), std::atan2(0.4, 1.0));
}

TEST(VfhPaper, FullySurroundedHasNoDirection) {
  Vfh vfh(grid_params(VfhVariant::paper));
  std::vector<double> r(360, 1.0), t(360);
  for (int j = 0; j < 360; ++j) t[static_cast<std::size_t>(j)] = (j - 180) * 2.0 * kPi / 360;
  VfhInput in;
  in.ranges = r;
  in.angles = t;
  const auto out = vfh.step(in);
  EXPECT_FALSE(out.steering_rad.has_value());
  for (auto m : out.masked) EXPECT_EQ(m, 1);
}

TEST(VfhClassic, FreeSpaceSteersExactlyAtTheTarget) {
  TestGrid g;
  Vfh vfh(grid_params(VfhVariant::classic));
  VfhInput in;
  in.grid = g.view;
  in.target_rad = 0.3;
  const auto out = vfh.step(in);
  ASSERT_TRUE(out.steering_rad);
  EXPECT_EQ(*out.steering_rad, 0.3);
  for (double h : out.polar) EXPECT_EQ(h, 0.0);
}

TEST(VfhClassic, ObstacleDeadAheadDeviatesToAFreeSide) {
  TestGrid g;
  g.box(1.0, 1.3, -0.4, 0.4, 1.0f);
  Vfh vfh(grid_params(VfhVariant::classic));
  VfhInput in;
  in.grid = g.view;
  in.target_rad = 0.0;
  const auto out = vfh.step(in);
  EXPECT_EQ(out.binary[180], 1);  // midpoint +0.5°, straight into the box
  EXPECT_EQ(out.binary[179], 1);
  ASSERT_TRUE(out.steering_rad);
  const double s = *out.steering_rad;
  EXPECT_GT(std::abs(s), std::atan2(0.4, 1.0));  // outside the box's angular span
  EXPECT_LT(std::abs(s), kPi / 2);               // forward-ish, toward a free side
  // It lies in a free sector: nearest midpoint's masked value is 0.
  const auto& m = vfh.sector_angles();
  std::size_t nearest = 0;
  for (std::size_t k = 1; k < m.size(); ++k)
    if (std::abs(m[k] - s) < std::abs(m[nearest] - s)) nearest = k;
  EXPECT_EQ(out.masked[nearest], 0);
  // Symmetric scene: both wide-valley candidates cost the same, the smaller angle (right) wins.
  EXPECT_LT(s, 0.0);
}

TEST(VfhClassic, WindowLimitsWhatIsSeen) {
  TestGrid g;
  g.box(3.0, 3.3, -0.4, 0.4, 1.0f);
  VfhParams p = grid_params(VfhVariant::classic);
  VfhInput in;
  in.grid = g.view;
  {
    Vfh vfh(p);  // default window 161 cells = ±4 m: the box at 3 m counts
    const auto out = vfh.step(in);
    EXPECT_GT(out.polar[180], 0.0);
  }
  p.window_cells = 41;  // ±1 m: the box is outside
  Vfh vfh(p);
  const auto out = vfh.step(in);
  EXPECT_EQ(out.polar[180], 0.0);
  ASSERT_TRUE(out.steering_rad);
  EXPECT_EQ(*out.steering_rad, 0.0);
}

TEST(VfhClassic, FullySurroundedHasNoDirection) {
  TestGrid g;
  g.fill(
      [](double x, double y) {
        const double d = std::hypot(x, y);
        return d > 0.8 && d < 1.0;
      },
      1.0f);
  Vfh vfh(grid_params(VfhVariant::classic));
  VfhInput in;
  in.grid = g.view;
  const auto out = vfh.step(in);
  EXPECT_FALSE(out.steering_rad.has_value());
  for (auto m : out.masked) EXPECT_EQ(m, 1);
}

TEST(VfhClassic, HysteresisKeepsSectorsBetweenThresholds) {
  // One cell, centre (1.025, 0.025): d² = 1.050625 + 0.000625 = 1.05125; window ±4 m so
  // m = c²·(2 − d²/16) = c²·1.934296875. Thresholds [0.3, 1.0]: c = 0.5 gives 0.48357 (between),
  // c = 1 gives 1.934 (blocked). Sector 180 (+0.5°) lies within γ = asin(0.16/1.0253) = 0.157.
  TestGrid g;
  const int ix = 120, iy = 100;  // (−5 + 120.5·0.05, −5 + 100.5·0.05)
  VfhParams p = grid_params(VfhVariant::classic);
  p.threshold_low = 0.3;
  p.threshold_high = 1.0;
  Vfh vfh(p);
  VfhInput in;
  in.grid = g.view;
  auto run = [&](float c) {
    g.at(ix, iy) = c;
    return vfh.step(in);
  };
  auto out = run(0.5f);
  EXPECT_NEAR(out.polar[180], 0.25 * 1.934296875, 1e-12);
  EXPECT_EQ(out.polar[0], 0.0);
  EXPECT_EQ(out.binary[180], 0);  // between, fresh object starts free
  out = run(1.0f);
  EXPECT_NEAR(out.polar[180], 1.934296875, 1e-12);
  EXPECT_EQ(out.binary[180], 1);
  out = run(0.5f);
  EXPECT_EQ(out.binary[180], 1);  // between: keeps blocked
  out = run(0.0f);
  EXPECT_EQ(out.binary[180], 0);  // below low
  out = run(0.5f);
  EXPECT_EQ(out.binary[180], 0);  // between: keeps free
}

TEST(VfhClassic, RotatingTheWholeSceneGivesTheSameHistogram) {
  // Box 1 m ahead, vehicle facing +x at the origin vs. the scene turned by 90° (facing +y):
  // a quarter turn maps cells onto cells, so the robot-frame histograms agree.
  TestGrid a, b;
  a.box(1.0, 1.3, -0.4, 0.1, 1.0f);
  b.box(-0.1, 0.4, 1.0, 1.3, 1.0f);
  Vfh va(grid_params(VfhVariant::classic)), vb(grid_params(VfhVariant::classic));
  VfhInput ia, ib;
  ia.grid = a.view;
  ib.grid = b.view;
  ib.pose = {0.0, 0.0, kPi / 2};
  const auto oa = va.step(ia), ob = vb.step(ib);
  for (std::size_t k = 0; k < oa.polar.size(); ++k) EXPECT_NEAR(oa.polar[k], ob.polar[k], 1e-9);
  ASSERT_TRUE(oa.steering_rad && ob.steering_rad);
  EXPECT_NEAR(*oa.steering_rad, *ob.steering_rad, 1e-9);
  EXPECT_GT(*oa.steering_rad, 0.0);  // the box leans right (y down to −0.4): go left
}

TEST(Vfh, HostileInputKeepsTheOutputWellFormed) {
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  std::vector<double> r = {nan, -1.0, 0.0, inf, 1e300, 0.5, 1.0, 2.0};
  std::vector<double> t = {0.0, 1e300, -1e300, inf, nan, 7.0, -7.0, 3.2};  // 7 values: sizes differ
  t.pop_back();
  TestGrid g;
  g.box(0.5, 0.7, -0.2, 0.2, 1.0f);
  for (auto v : {VfhVariant::matlab, VfhVariant::paper, VfhVariant::classic}) {
    Vfh vfh(grid_params(v));
    for (double target : {nan, inf, -inf, 1e300, 4.0}) {
      for (const Pose2 pose : {Pose2{}, Pose2{nan, 0.0, 0.0}, Pose2{1e12, -1e12, inf}}) {
        VfhInput in;
        in.ranges = r;
        in.angles = t;
        in.target_rad = target;
        in.pose = pose;
        in.grid = g.view;
        const auto out = vfh.step(in);
        ASSERT_EQ(out.polar.size(), 360u);
        ASSERT_EQ(out.masked.size(), 360u);
        if (out.steering_rad) {
          EXPECT_TRUE(std::isfinite(*out.steering_rad)) << to_string(v);
          EXPECT_LE(std::abs(*out.steering_rad), kPi);
        }
      }
    }
  }
}

}  // namespace
}  // namespace agv
