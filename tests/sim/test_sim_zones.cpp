// Zones in the simulator: a keep-out zone that no lidar sees is still avoided (its boundary is a
// virtual lidar return), a slow zone caps the commanded speed, and a zone out of every lidar's
// reach changes nothing, bit for bit.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/simulator.hpp"
#include "tests/sim/sim_fixture.hpp"

namespace agv {
namespace {

using test::three_vehicles;

Zone square_zone(ZoneKind kind, double x0, double y0, double x1, double y1) {
  Zone z;
  z.name = "zone";
  z.kind = kind;
  z.shape = ZonePolygon{{{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}};
  return z;
}

/// Runs `s` to the end; true when any vehicle's body ever overlapped a keep-out zone `probe`.
bool ever_inside(Scenario s, const Zone& probe) {
  Simulator sim(std::move(s));
  const std::vector<Zone> probes{probe};
  bool inside = false;
  while (!sim.finished()) {
    sim.step();
    for (const VehicleState& v : sim.vehicles())
      inside = inside || keep_out_at(probes, v.pose.position(), v.body_radius_m) != nullptr;
  }
  return inside;
}

TEST(SimZones, AVehicleDrivenAtAKeepOutZoneDoesNotEnterIt) {
  // Across the leader's straight line to (12, 0).
  const Zone zone = square_zone(ZoneKind::keep_out, 5, -1, 6, 1);
  ASSERT_TRUE(ever_inside(three_vehicles(), zone));  // without it the leader drives through
  Scenario s = three_vehicles();
  s.world.zones = {zone};
  EXPECT_FALSE(ever_inside(s, zone));
  Simulator sim(std::move(s));
  while (!sim.finished()) sim.step();
  EXPECT_TRUE(sim.metrics().goal_reached);  // around it
}

TEST(SimZones, AKeepOutZoneAcrossTheWorldStopsTheFormationBeforeIt) {
  const Zone zone = square_zone(ZoneKind::keep_out, 5, -8, 6, 8);
  Scenario s = three_vehicles();
  s.world.zones = {zone};
  s.params.sim.duration_s = 40;
  EXPECT_FALSE(ever_inside(s, zone));
  Simulator sim(std::move(s));
  while (!sim.finished()) sim.step();
  EXPECT_FALSE(sim.metrics().goal_reached);
  for (const VehicleState& v : sim.vehicles()) EXPECT_LT(v.pose.x, 5.0 - v.body_radius_m) << v.id;
}

/// The largest |v| commanded to vehicle 0 while its body overlapped `slow`.
double fastest_inside(Scenario s, const Zone& slow) {
  Simulator sim(std::move(s));
  const std::vector<Zone> probes{slow};
  double fastest = 0.0;
  while (!sim.finished()) {
    sim.step();
    const VehicleState& v = sim.vehicles()[0];
    if (slow_zone_at(probes, v.pose.position(), v.body_radius_m) != nullptr)
      fastest = std::max(fastest, std::abs(v.command.v_mps));
  }
  return fastest;
}

TEST(SimZones, ASlowZoneCapsTheCommandedSpeedInside) {
  Zone slow = square_zone(ZoneKind::slow, 5, -2, 8, 2);
  slow.speed_limit_mps = 0.2;
  ASSERT_GT(fastest_inside(three_vehicles(), slow), 0.5);  // 0.6 m/s without the zone
  Scenario s = three_vehicles();
  s.world.zones = {slow};
  // Braked before the edge at the drive's acceleration limit: within one control period's
  // acceleration of the limit when the body first overlaps, at the limit afterwards.
  const DriveParams d = s.params.drive;
  const double one_period = d.max_linear_accel_mps2 * s.params.sim.control_period_s;
  EXPECT_LE(fastest_inside(s, slow), 0.2 + one_period);
  Simulator sim(std::move(s));
  while (!sim.finished()) sim.step();
  EXPECT_TRUE(sim.metrics().goal_reached);
}

TEST(SimZones, ZonesOutOfReachChangeNothingBitForBit) {
  Scenario far = three_vehicles();
  far.world.zones = {square_zone(ZoneKind::keep_out, 100, 100, 101, 101)};
  Simulator a(three_vehicles()), b(std::move(far));
  while (!a.finished()) a.step();
  while (!b.finished()) b.step();
  EXPECT_EQ(a.state_hash(), b.state_hash());
  EXPECT_EQ(a.metrics().steps, b.metrics().steps);
}

}  // namespace
}  // namespace agv
