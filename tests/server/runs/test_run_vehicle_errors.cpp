// The errors an external vehicle reports about itself (VDA 5050 state.errors, handed to the Fleet
// by its source) in a run: each new errorType is an event and a vehicle_error alarm with the
// vehicle's own words and a severity from its level, deduplicated by vehicle and errorType, and
// cleared when the vehicle stops reporting it. The vehicles are fake
// (tests/server/runs/fake_fleet.hpp); the errors are set in the Fleet as the VDA 5050 source sets
// them (tests/server/vda5050/test_vda5050_source.cpp checks that side).
#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "tests/server/runs/fake_fleet.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;
using test::body_json;
using test::FakeFleetEnv;
using test::near_slots_doc;
using test::wait_until;

std::vector<AlarmRecord> vehicle_errors(const test::FleetEnv& env, const std::string& run_id) {
  std::vector<AlarmRecord> out;
  for (const AlarmRecord& a : env.runs->alarms().open_alarms())
    if (a.kind == AlarmKind::vehicle_error && a.source.run_id == run_id) out.push_back(a);
  return out;
}

const VehicleError kRejected{"orderUpdateError", false, "invalid orderUpdateId",
                             "topic=order, orderId=o1, orderUpdateId=3", true};
const VehicleError kFatal{"batteryLowError", true, "battery below 10 %", "", false};

TEST(RunVehicleErrors, BecomeEventsAndAlarmsInTheVehiclesWordsUntilTheyLeaveItsState) {
  FakeFleetEnv env;
  const std::string id = env.dispatch(near_slots_doc("vehicle_errors"));
  ASSERT_TRUE(wait_until([&] { return env.fake.get("agv1").velocity_cmds > 5; }, 3s));

  env.fleet.set_errors("agv2", {kRejected, kFatal});
  ASSERT_TRUE(wait_until([&] { return vehicle_errors(env, id).size() == 2; }, 2s));
  std::vector<LiveEvent> rejected = env.events(id, "order_rejected");
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_EQ(rejected[0].vehicle_id, "agv2");
  EXPECT_EQ(rejected[0].detail,
            "WARNING orderUpdateError: invalid orderUpdateId (topic=order, orderId=o1, "
            "orderUpdateId=3)");
  std::vector<LiveEvent> errors = env.events(id, "vehicle_error");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].detail, "FATAL batteryLowError: battery below 10 %");
  for (const AlarmRecord& a : vehicle_errors(env, id)) {
    EXPECT_EQ(a.source.vehicle_id, "agv2");
    EXPECT_EQ(a.state, AlarmState::active);
    if (a.condition == "batteryLowError") {
      EXPECT_EQ(a.severity, AlarmSeverity::critical);
      EXPECT_EQ(a.message, "vehicle agv2 reports FATAL batteryLowError: battery below 10 %");
    } else {
      EXPECT_EQ(a.condition, "orderUpdateError");
      EXPECT_EQ(a.severity, AlarmSeverity::warning);
    }
  }
  // Over REST and in the store: the level's severity, the vehicle's words.
  const json listed = body_json(env.call("GET", "/api/v1/alarms?state=active"));
  int critical = 0;
  for (const json& a : listed["alarms"])
    if (a["kind"] == "vehicle_error" && a["severity"] == "critical") ++critical;
  EXPECT_EQ(critical, 1) << listed;

  // The same errors reported again (every state message repeats them): no new event or alarm;
  // a second error of a type already present is the same condition.
  VehicleError again = kRejected;
  again.description = "another order refused";
  env.fleet.set_errors("agv2", {kRejected, kFatal, again});
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(vehicle_errors(env, id).size(), 2u);
  EXPECT_EQ(env.events(id, "order_rejected").size(), 1u);

  // The rejection leaves the vehicle's state: its alarm clears, the fatal one stays.
  env.fleet.set_errors("agv2", {kFatal});
  ASSERT_TRUE(wait_until([&] { return !env.events(id, "vehicle_error_cleared").empty(); }, 2s));
  EXPECT_EQ(env.events(id, "vehicle_error_cleared")[0].detail, "orderUpdateError");
  for (const AlarmRecord& a : vehicle_errors(env, id))
    EXPECT_EQ(a.state, a.condition == "batteryLowError" ? AlarmState::active
                                                        : AlarmState::cleared_unacknowledged)
        << a.message;

  // Raised again after it cleared: a new alarm, a new event.
  env.fleet.set_errors("agv2", {kFatal, kRejected});
  ASSERT_TRUE(wait_until([&] { return env.events(id, "order_rejected").size() == 2; }, 2s));
  EXPECT_EQ(vehicle_errors(env, id).size(), 3u);

  // Not a blocking kind: the run is not paused by them and ends; its alarms are cleared then.
  EXPECT_FALSE(env.runs->paused(id));
  const RunRecord r = env.wait_final(id);
  EXPECT_EQ(r.status, RunStatus::succeeded) << r.error.value_or("");
  for (const AlarmRecord& a : vehicle_errors(env, id))
    EXPECT_NE(a.state, AlarmState::active) << a.message;
}

}  // namespace
}  // namespace agv
