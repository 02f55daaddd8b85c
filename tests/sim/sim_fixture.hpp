#pragma once
// Small synthetic scenarios shared by the simulator tests.
#include "sim/scenario.hpp"

namespace agv::test {

/// Leader agv1 at the origin facing +x, followers agv2 (-3, 2) and agv3 (-3, -2), triangle, one
/// waypoint (12, 0) at 0.6 m/s, 60 s, no obstacles.
inline Scenario three_vehicles() {
  Scenario s;
  s.name = "unit";
  s.world.bounds = {-8, -8, 20, 8};
  s.vehicles = {{"agv1", {0, 0, 0}, 0.15}, {"agv2", {-3, 2, 0}, 0.15}, {"agv3", {-3, -2, 0}, 0.15}};
  s.mission.leader = "agv1";
  s.mission.followers = {"agv2", "agv3"};
  s.mission.waypoints = {{12, 0}};
  s.mission.speed_mps = 0.6;
  s.params.sim.duration_s = 60;
  return s;
}

}  // namespace agv::test
