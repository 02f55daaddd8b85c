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
  EXPECT_EQ(hash_hex(sim.state_hash()), "88416a29cab22145");
  EXPECT_EQ(sim.motion(1).mode_changes, 35);  // agv2, chattering
  EXPECT_EQ(sim.motion(1).quick_mode_changes, 11);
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
