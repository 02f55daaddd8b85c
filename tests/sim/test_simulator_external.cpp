// External vehicles (real ones over UDP) in the simulator: measured poses instead of integration,
// the variable real-time step with the lidar on its period in time, and relay mode.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/simulator.hpp"
#include "tests/sim/sim_fixture.hpp"

namespace agv {
namespace {

using test::three_vehicles;

/// Equal ranges, NaN (no return) equal to NaN.
bool same_ranges(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (!(a[k] == b[k] || (std::isnan(a[k]) && std::isnan(b[k])))) return false;
  return true;
}

TEST(SimulatorExternal, ExternalVehicleIsNotIntegratedButCommanded) {
  Scenario sc = three_vehicles();
  sc.vehicles[2].source = VehicleSource::json;
  Simulator sim(sc);
  EXPECT_FALSE(sim.is_external(0));
  EXPECT_TRUE(sim.is_external(2));
  EXPECT_EQ(sim.vehicles()[2].source, VehicleSource::json);
  for (int k = 0; k < 20; ++k) sim.step();
  // agv3 is where it was measured (its placeholder), although guidance commands it forward.
  EXPECT_EQ(sim.vehicles()[2].pose.x, -3.0);
  EXPECT_EQ(sim.vehicles()[2].pose.y, -2.0);
  EXPECT_GT(sim.vehicles()[2].command.v_mps, 0.0);
  // The simulated ones moved (1 s at up to 0.6 m/s).
  EXPECT_GT(sim.vehicles()[0].pose.x, 0.1);
  // A measured pose is taken as is.
  ASSERT_TRUE(sim.set_external_pose(2, {-2.5, -1.5, 0.3}, {0.2, 0.0}));
  sim.step();
  EXPECT_EQ(sim.vehicles()[2].pose.x, -2.5);
  EXPECT_EQ(sim.vehicles()[2].pose.theta, 0.3);
  // Simulated vehicles refuse measured poses.
  EXPECT_FALSE(sim.set_external_pose(0, {5, 5, 0}));
  EXPECT_FALSE(sim.set_external_pose(7, {5, 5, 0}));
  EXPECT_NE(sim.vehicles()[0].pose.x, 5.0);
}

TEST(SimulatorExternal, VariableStepOfTheControlPeriodMatchesTheFixedStep) {
  // The same dt every time: same decisions; time is summed instead of multiplied, so the poses
  // agree to rounding, and the lidar scans on the same ticks (every 0.2 s = 4 steps).
  Simulator fixed(three_vehicles()), variable(three_vehicles());
  for (int k = 0; k < 200; ++k) {
    fixed.step();
    variable.step(0.05);
  }
  EXPECT_NEAR(variable.time(), 10.0, 1e-9);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(variable.vehicles()[i].pose.x, fixed.vehicles()[i].pose.x, 1e-6);
    EXPECT_NEAR(variable.vehicles()[i].pose.y, fixed.vehicles()[i].pose.y, 1e-6);
  }
  variable.step(0.0);  // no time: nothing
  variable.step(-1.0);
  EXPECT_EQ(variable.steps(), 200u);
}

/// three_vehicles() with agv3 (index 2 of 3) external, 1 m from a wall, 1 mm range noise (every
/// scan differs from the one before); `steps` real-time steps of 10 ms. Returns the steps on which
/// agv3's scan changed, and leaves the last scan in *last_scan.
std::vector<int> external_scan_steps(bool stagger, int steps, bool busy,
                                     std::vector<double>* last_scan) {
  Scenario sc = three_vehicles();
  sc.vehicles[2].source = VehicleSource::mavlink;
  sc.world.obstacles.push_back({"wall", Wall{{-6, -7}, {6, -7}, 0.1}});
  sc.params.lidar.stagger = stagger;
  sc.params.lidar.noise_stddev_m = 0.001;
  Simulator sim(sc);
  EXPECT_TRUE(sim.set_external_pose(2, {-3, -6, 0}));
  std::vector<int> changed_at;
  std::vector<double> last = sim.scan(2).ranges;
  for (int k = 1; k <= steps; ++k) {
    if (sim.step_decide(0.01)) sim.step_sense(busy);
    if (!same_ranges(sim.scan(2).ranges, last)) changed_at.push_back(k);
    last = sim.scan(2).ranges;
  }
  if (last_scan) *last_scan = last;
  return changed_at;
}

TEST(SimulatorExternal, LidarScansOnItsPeriodInTimeNotInSteps) {
  // agv3 (index 2 of 3) is external; moved next to a wall, its scan changes only when its period
  // has elapsed in time, however many 10 ms steps that takes. Staggered (the default), vehicle i
  // of n starts its period at 0.2·i/n s: agv3's first scan is due at 0.2·(1 + 2/3) = 0.333 s
  // (step 34), then every 0.2 s (step 54); unstaggered every vehicle at 0.2 s (step 20), 0.4 s.
  for (const bool stagger : {true, false}) {
    std::vector<double> ranges;
    EXPECT_EQ(external_scan_steps(stagger, 60, false, &ranges),
              stagger ? (std::vector<int>{34, 54}) : (std::vector<int>{20, 40, 60}))
        << stagger;
    // The beam straight down (−90°, robot frame at θ = 0) sees the wall: 1 m − 0.05 m half
    // thickness (± the 1 mm noise).
    double best = 1e9;
    for (double r : ranges) best = std::min(best, r);
    EXPECT_NEAR(best, 0.95, 0.005);
  }
}

TEST(SimulatorExternal, BusyPostponesSensingByAtMostThreeSteps) {
  // Unstaggered, agv3's scan is due at step 20 (0.2 s of 10 ms steps). While the caller says it
  // is busy (a pose waiting), the scan waits, but never more than kMaxDeferredSteps = 3 steps;
  // once done, the next one is due on its period again (0.4 s: step 40).
  EXPECT_EQ(external_scan_steps(false, 45, false, nullptr), (std::vector<int>{20, 40}));
  EXPECT_EQ(external_scan_steps(false, 45, true, nullptr), (std::vector<int>{23, 43}));
}

TEST(SimulatorExternal, RelayRunsNoGuidanceForExternalVehiclesAndJudgesTheGoalFromPoses) {
  Scenario sc = three_vehicles();
  sc.vehicles[0].source = VehicleSource::json;  // the leader, real
  sc.mission.mode = RunMode::relay;
  sc.params.sim.settle_time_s = 2.0;
  Simulator sim(sc);
  ASSERT_TRUE(sim.relay());
  ASSERT_TRUE(sim.set_external_pose(0, {0.5, 0, 0}, {0.4, 0.1}));
  sim.step(0.05);
  const VehicleState& lead = sim.vehicles()[0];
  EXPECT_EQ(lead.mode, GuidanceMode::idle);  // no guidance run for it
  EXPECT_EQ(lead.command.v_mps, 0.4);        // its command is what it does
  EXPECT_EQ(lead.command.omega_radps, 0.1);
  EXPECT_NE(sim.vehicles()[1].mode, GuidanceMode::idle);  // simulated followers are guided
  EXPECT_FALSE(sim.metrics().goal_reached);
  // The leader reports itself 0.3 m from the last waypoint (< capture_enter_m = 0.4): goal.
  ASSERT_TRUE(sim.set_external_pose(0, {11.7, 0, 0}, {}));
  sim.step(0.05);
  EXPECT_TRUE(sim.metrics().goal_reached);
  bool event = false;
  for (const SimEvent& e : sim.step_events())
    event |= e.kind == EventKind::goal_reached && e.vehicle == "agv1";
  EXPECT_TRUE(event);
}

TEST(SimulatorExternal, ControlModeGuidesExternalVehiclesLikeSimulatedOnes) {
  // In control mode the command computed for an external vehicle is what the simulator would
  // apply to a simulated one at the same pose: same first decision for agv2 both ways.
  Scenario a = three_vehicles();
  Scenario b = three_vehicles();
  b.vehicles[1].source = VehicleSource::json;
  Simulator sa(a), sb(b);
  sa.step();
  sb.step();
  EXPECT_EQ(sa.vehicles()[1].command.v_mps, sb.vehicles()[1].command.v_mps);
  EXPECT_EQ(sa.vehicles()[1].command.omega_radps, sb.vehicles()[1].command.omega_radps);
}

}  // namespace
}  // namespace agv
