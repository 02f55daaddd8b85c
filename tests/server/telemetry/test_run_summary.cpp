// The run summary's motion-quality object (server/telemetry/run_summary.hpp).
#include "server/telemetry/run_summary.hpp"

#include <gtest/gtest.h>

#include "tests/sim/sim_fixture.hpp"

namespace agv {
namespace {

TEST(RunSummary, MotionQualityPerVehicleAndTotal) {
  Simulator sim(test::three_vehicles());
  for (int k = 0; k < 200 && !sim.finished(); ++k) sim.step();
  const nlohmann::json j = summary_json(sim, 1.0);
  ASSERT_TRUE(j.contains("motion"));
  const nlohmann::json& m = j["motion"];
  int sum = 0;
  for (const char* id : {"agv1", "agv2", "agv3"}) {
    const nlohmann::json& v = m["vehicles"][id];
    for (const char* key :
         {"mode_changes", "quick_mode_changes", "turn_rate_reversals", "peak_linear_accel_mps2",
          "peak_angular_accel_radps2", "rms_angular_accel_radps2"})
      EXPECT_TRUE(v.contains(key)) << id << " " << key;
    sum += v["mode_changes"].get<int>();
  }
  EXPECT_EQ(m["total"]["mode_changes"].get<int>(), sum);
  EXPECT_EQ(m["total"]["mode_changes"].get<int>(), sim.motion_total().mode_changes);
  // Vehicles start at rest and drive off: some acceleration was commanded.
  EXPECT_GT(m["total"]["peak_linear_accel_mps2"].get<double>(), 0.0);
}

}  // namespace
}  // namespace agv

#include <memory>

#include "server/scenario/scenario_loader.hpp"

namespace agv {
namespace {

std::unique_ptr<Simulator> run_paper(bool paper_motion) {
  Result<StationScenario> l = load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/paper.json");
  EXPECT_TRUE(l.ok());
  StationScenario sc = *l;
  if (paper_motion) {  // the paper's unlimited, memoryless motion
    sc.params.guidance.mode_dwell_s = 0.0;
    sc.params.drive.max_linear_accel_mps2 = 0.0;
    sc.params.drive.max_angular_accel_radps2 = 0.0;
  }
  auto sim = std::make_unique<Simulator>(sc);
  while (!sim->finished()) sim->step();
  return sim;
}

TEST(MotionQuality, WithoutDwellAndLimitsThePaperRunIsUnchanged) {
  const auto run = run_paper(true);
  const Simulator& sim = *run;
  // 88416a29cab22145 (agv2: 35 changes, 11 quick) before the slot's free point
  // (control/recovery.hpp): near o1 a follower's slot lies in the obstacle and is pulled back;
  // 58a837e5ba7467ad before VFH+'s sector midpoints took MATLAB Coder's rounding order.
  EXPECT_EQ(hash_hex(sim.state_hash()), "1470e9b227c5533b");
  EXPECT_EQ(sim.motion(1).mode_changes, 37);  // agv2, chattering
  EXPECT_EQ(sim.motion(1).quick_mode_changes, 13);
}

TEST(MotionQuality, PaperScenarioKeepsItsMetricsWithLessChatter) {
  const auto run = run_paper(false);
  const Simulator& sim = *run;
  EXPECT_TRUE(sim.metrics().goal_reached);
  EXPECT_EQ(sim.metrics().collisions, 0);
  EXPECT_LE(sim.metrics().final_formation_error_m, 0.05);
  const MotionQuality q = sim.motion_total();
  EXPECT_EQ(q.quick_mode_changes, 0);
  EXPECT_LE(q.mode_changes, 30);  // 62 without the dwell
  EXPECT_LE(q.peak_linear_accel_mps2, 2.5 + 1e-9);
  EXPECT_LE(q.peak_angular_accel_radps2, 12.0);  // 10 rad/s², but saturate may scale further
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

std::unique_ptr<Simulator> run_file(const std::string& name, void (*edit)(Scenario&) = nullptr) {
  Result<StationScenario> l =
      load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/" + name + ".json");
  EXPECT_TRUE(l.ok());
  Scenario sc = *l;
  if (edit != nullptr) edit(sc);
  auto sim = std::make_unique<Simulator>(sc);
  while (!sim->finished()) sim->step();
  return sim;
}

TEST(RunOutcome, PaperRunStateHash) {
  // Changed from 72aaaf976db479bd with the slot's free point (control/recovery.hpp): near o1 a
  // follower's slot lies in the obstacle and is pulled back towards the leader; from
  // 85cc3bd86d7248ce when VFH+'s sector midpoints took MATLAB Coder's rounding order (the
  // steering directions built from them moved by an ulp).
  EXPECT_EQ(hash_hex(run_file("paper")->state_hash()), "b9787bb486d1d6fd");
}

TEST(RunOutcome, AFollowerWhoseSlotEndsInAnObstacleIsNamed) {
  // An obstacle on agv2's final slot (goal (28, 0), slot (−1.3, +0.75) behind and left).
  const auto sim = run_file("paper", [](Scenario& sc) {
    sc.world.obstacles.push_back({"on_slot", Circle{{26.7, 0.75}, 0.4}});
  });
  const RunMetrics& m = sim->metrics();
  EXPECT_TRUE(m.goal_reached);
  EXPECT_EQ(m.collisions, 0);
  ASSERT_EQ(m.out_of_formation.size(), 1u);
  EXPECT_EQ(m.out_of_formation[0].vehicle, "agv2");
  EXPECT_GT(m.out_of_formation[0].error_m, sim->scenario().params.sim.formation_tolerance_m);
  const std::optional<std::string> why = formation_failure(*sim);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("agv2"), std::string::npos) << *why;
  EXPECT_EQ(why->find("agv3"), std::string::npos) << *why;
  const nlohmann::json j = summary_json(*sim, 1.0);
  ASSERT_EQ(j["out_of_formation"].size(), 1u);
  EXPECT_EQ(j["out_of_formation"][0]["vehicle"], "agv2");
}

TEST(RunOutcome, AFormedRunNamesNobody) {
  const auto sim = run_file("paper");
  EXPECT_TRUE(sim->metrics().out_of_formation.empty());
  EXPECT_FALSE(formation_failure(*sim).has_value());
  EXPECT_TRUE(summary_json(*sim, 1.0)["out_of_formation"].empty());
}

TEST(SlotThroughObstacle, EndsWithoutCollisionAndTheFollowerRejoins) {
  const auto sim = run_file("slot_through_obstacle");
  const RunMetrics& m = sim->metrics();
  EXPECT_EQ(m.collisions, 0);
  EXPECT_TRUE(m.goal_reached);
  // agv2 left its slot for the wall's free side and is back in it at the end.
  EXPECT_TRUE(m.out_of_formation.empty());
  EXPECT_LE(m.final_formation_error_m, 0.05);
  EXPECT_GT(m.min_obstacle_clearance_m, 0.05);
}

TEST(Latency, ZeroLatencyIsTheInstantRunAndPredictionHelps) {
  // The latencies 0 (explicitly) reproduce the instant decisions bit for bit.
  const auto instant = run_file("paper");
  const auto zero = run_file("paper", [](Scenario& sc) {
    sc.params.sim.pose_latency_s = 0.0;
    sc.params.sim.command_latency_s = 0.0;
    sc.params.sim.latency_prediction = false;
  });
  EXPECT_EQ(instant->state_hash(), zero->state_hash());
  // 100 ms + 100 ms: with the prediction the paper run keeps its figures, with less chatter
  // than without it (without: one collision, 232 turn reversals against 43).
  const auto predicted = run_file("paper", [](Scenario& sc) {
    sc.params.sim.pose_latency_s = 0.1;
    sc.params.sim.command_latency_s = 0.1;
  });
  const auto raw = run_file("paper", [](Scenario& sc) {
    sc.params.sim.pose_latency_s = 0.1;
    sc.params.sim.command_latency_s = 0.1;
    sc.params.sim.latency_prediction = false;
  });
  EXPECT_TRUE(predicted->metrics().goal_reached);
  EXPECT_EQ(predicted->metrics().collisions, 0);
  EXPECT_LE(predicted->metrics().final_formation_error_m, 0.05);
  EXPECT_LT(predicted->motion_total().turn_reversals, raw->motion_total().turn_reversals);
  EXPECT_LT(predicted->motion_total().mode_changes, raw->motion_total().mode_changes);
}

TEST(Latency, TheScanIsReadFromTheDecisionPose) {
  // Seeds 14 and 43 of tests/load/latency_sweep.sh (100 + 100 ms, prediction, lidar noise
  // 0.01 m) collided while VFH+ read the scan in the frame it was taken in and steered from the
  // predicted pose (scan_in_frame, control/latency.hpp).
  for (const std::uint64_t seed : {14u, 43u}) {
    Result<StationScenario> l = load_scenario_file(std::string(AGV_SCENARIO_DIR) + "/paper.json");
    ASSERT_TRUE(l.ok());
    Scenario sc = *l;
    sc.seed = seed;
    sc.params.lidar.noise_stddev_m = 0.01;
    sc.params.sim.pose_latency_s = 0.1;
    sc.params.sim.command_latency_s = 0.1;
    Simulator sim(sc);
    while (!sim.finished()) sim.step();
    EXPECT_EQ(sim.metrics().collisions, 0) << "seed " << seed;
    EXPECT_TRUE(sim.metrics().goal_reached) << "seed " << seed;
    EXPECT_LE(sim.metrics().final_formation_error_m, 0.05) << "seed " << seed;
  }
}

}  // namespace
}  // namespace agv
