// Placement checks judge a vehicle against an obstacle with the simulator's geometry
// (agv::clearance): a scenario the loader accepts starts without a collision, and one it refuses
// for an overlap is one the simulator would start in contact.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "server/scenario/scenario_loader.hpp"
#include "sim/simulator.hpp"
#include "sim/world.hpp"

namespace agv {
namespace {

using json = nlohmann::json;

json paper_json() {
  std::ifstream in(std::string(AGV_SCENARIO_DIR) + "/paper.json", std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return json::parse(s.str());
}

bool overlaps_wall(const Result<StationScenario>& l) {
  for (const auto& p : issues_of(l))
    if (p.pointer == "/vehicles/2/pose" &&
        p.detail.find("overlaps static obstacle 'w'") != std::string::npos)
      return true;
  return false;
}

// A wall from (-6, -6) to (-2, -6), 0.2 m thick: its rectangle ends flat at x = -2. agv3 (body
// radius 0.15 m) is placed on the wall's axis beyond that end.
struct WallEnd {
  Wall wall{{-6.0, -6.0}, {-2.0, -6.0}, 0.2};
  double body_radius_m = 0.15;

  Result<StationScenario> place_at(Vec2 p) const {
    json j = paper_json();
    j["world"]["obstacles"].push_back({{"id", "w"},
                                       {"type", "wall"},
                                       {"from", {wall.a.x, wall.a.y}},
                                       {"to", {wall.b.x, wall.b.y}},
                                       {"thickness_m", wall.thickness_m}});
    j["vehicles"][2]["pose"] = {p.x, p.y, 0.0};
    j["vehicles"][2]["body_radius_m"] = body_radius_m;
    return parse_scenario(j.dump());
  }
};

TEST(ScenarioPlacement, BeyondAWallsEndIsFreeAsInTheSimulator) {
  const WallEnd w;
  // 0.2 m beyond the end: 0.2 m from the box, but only 0.1 m from a capsule of radius 0.1.
  const Vec2 p{-1.8, -6.0};
  ASSERT_GE(clearance(w.wall, p), w.body_radius_m);
  const Result<StationScenario> l = w.place_at(p);
  ASSERT_TRUE(l.ok()) << format_problems(issues_of(l));
  EXPECT_FALSE(overlaps_wall(l));

  const Simulator sim(*l);
  EXPECT_EQ(sim.metrics().collisions, 0);
  for (const SimEvent& e : sim.step_events()) EXPECT_NE(e.kind, EventKind::collision_obstacle);
  EXPECT_GE(sim.metrics().min_obstacle_clearance_m, 0.0);
}

TEST(ScenarioPlacement, ReachingIntoTheBoxNearItsEndIsRefused) {
  const WallEnd w;
  // 0.14 m beyond the end: the body reaches 0.01 m into the box.
  const Vec2 p{-1.86, -6.0};
  ASSERT_LT(clearance(w.wall, p), w.body_radius_m);
  const Result<StationScenario> l = w.place_at(p);
  EXPECT_FALSE(l.ok());
  EXPECT_TRUE(overlaps_wall(l)) << format_problems(issues_of(l));
  EXPECT_EQ(issues_of(l).size(), 1u) << format_problems(issues_of(l));
}

TEST(ScenarioPlacement, NearTheWallsCornerFollowsTheBox) {
  const WallEnd w;
  // Diagonally off the corner (-2, -5.9): the box is 0.16 m away, the capsule 0.14 m.
  const Vec2 free{-2.0 + 0.16 / std::sqrt(2.0), -5.9 + 0.16 / std::sqrt(2.0)};
  ASSERT_GE(clearance(w.wall, free), w.body_radius_m);
  EXPECT_TRUE(w.place_at(free).ok()) << format_problems(issues_of(w.place_at(free)));
  const Vec2 touching{-2.0 + 0.14 / std::sqrt(2.0), -5.9 + 0.14 / std::sqrt(2.0)};
  ASSERT_LT(clearance(w.wall, touching), w.body_radius_m);
  EXPECT_TRUE(overlaps_wall(w.place_at(touching)));
}

}  // namespace
}  // namespace agv
