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
