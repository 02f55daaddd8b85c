// MavlinkSource over loopback, the relay leader's mission: the upload (GCS side of the mission
// protocol) with its resends and failures, AUTO after it and HOLD on stop, the EKF origin the
// global items are placed from, re-sending and resuming.

#include "tests/server/link/mavlink_source_fixture.hpp"

namespace agv {
namespace {

using namespace mavlink_source_test;

/// agv1 with a configured EKF origin (a scenario's gps_origin): kOrigin's place, Zurich at 488 m.
ExternalVehicle mav_configured_at_zurich() {
  ExternalVehicle spec = mav("agv1", 1);
  spec.link.gps_origin = GpsOrigin{47.3977419, 8.5455938, 488.0};
  return spec;
}

TEST_F(SourceFixture, MissionUploadAnswersEveryRequestAndFinishesOnTheAck) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(heard(fleet, "agv1"));
  ASSERT_TRUE(fleet.send_mission("agv1", route_mission()));
  // ArduPilot: home placeholder, DO_CHANGE_SPEED, two waypoints.
  auto count = wait_msg<ml::MissionCount>(v, 2000ms);
  ASSERT_TRUE(count);
  EXPECT_EQ(count->count, 4);
  EXPECT_EQ(count->target_system, 1);
  EXPECT_EQ(count->target_component, 1);
  EXPECT_EQ(count->mission_type, 0);
  EXPECT_TRUE(detail_has(fleet, "agv1", "uploading mission (4 items)"));
  std::vector<ml::MissionItemInt> got;
  for (std::uint16_t seq = 0; seq < 4; ++seq) {
    request(v, seq,
            seq == 3);  // the last one with the deprecated MISSION_REQUEST: answered the same
    auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
    ASSERT_TRUE(it) << seq;
    EXPECT_EQ(it->seq, seq);
    got.push_back(*it);
  }
  request(v, 2);  // a repeated request (our item was lost): answered again
  auto again = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(again);
  EXPECT_EQ(*again, got[2]);
  // Home placeholder at the (unknown: local origin) position: the EKF origin itself.
  EXPECT_EQ(got[0].command, 16);
  EXPECT_EQ(got[0].frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(got[0].x, kOrigin.lat_e7);
  EXPECT_EQ(got[0].y, kOrigin.lon_e7);
  EXPECT_EQ(got[1].command, 178);
  EXPECT_EQ(got[1].param2, 0.6F);
  // (3 E, 4 N) and (6 E, 4 N) as lat/lon from the vehicle's EKF origin; frame
  // GLOBAL_RELATIVE_ALT_INT, z 0.
  const auto w0 = ml::enu_to_global_e7(kOrigin, 3.0, 4.0),
             w1 = ml::enu_to_global_e7(kOrigin, 6.0, 4.0);
  EXPECT_EQ(got[2].frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(got[2].x, w0->lat_e7);
  EXPECT_EQ(got[2].y, w0->lon_e7);
  EXPECT_EQ(got[3].x, w1->lat_e7);
  EXPECT_EQ(got[3].y, w1->lon_e7);
  EXPECT_EQ(got[2].x, got[3].x);  // same northing: same latitude
  EXPECT_GT(got[3].y, got[2].y);  // further east: larger longitude
  EXPECT_EQ(got[2].z, 0.0F);
  const auto back = ml::global_item_enu(got[3], kOrigin);
  EXPECT_NEAR(back->x, 6.0, 0.006);
  EXPECT_NEAR(back->y, 4.0, 0.006);
  for (const auto& it : got) EXPECT_EQ(it.target_system, 1);
  EXPECT_FALSE(v.wait_command(50ms, 512));  // the origin was known: never asked for
  mission_ack(v, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "mission uploaded (4 items)"));
  // Not engaged by the station: the mode is left alone.
  EXPECT_FALSE(v.wait_command(400ms, 176));
  v.heartbeat();  // the upload state stays in the detail across heartbeats
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(detail_of(fleet, "agv1"), "HOLD disarmed; mission uploaded (4 items)");
}

TEST_F(SourceFixture, MissionCountAndItemsAreResentOnTimeoutThenTheUploadFails) {
  fleet.register_vehicles({mav("agv1", 1, Autopilot::px4)});
  MavlinkSourceOptions o;
  o.mission_timeout_s = 0.15;
  o.mission_retries = 2;
  start(o);
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin, 12, 0, 1);
  ASSERT_NO_FATAL_FAILURE(send_route_once_heard(fleet));
  // PX4: no home item: DO_CHANGE_SPEED + 2 waypoints. The first COUNT is "lost": it comes again.
  auto c1 = wait_msg<ml::MissionCount>(v, 1000ms);
  auto c2 = wait_msg<ml::MissionCount>(v, 1000ms);
  ASSERT_TRUE(c1 && c2);
  EXPECT_EQ(c2->count, 3);
  request(v, 0);
  auto i0 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  ASSERT_TRUE(i0);
  EXPECT_EQ(i0->command, 178);
  // No further request: the last item is resent after each timeout (2 more), then it fails.
  auto r1 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  auto r2 = wait_msg<ml::MissionItemInt>(v, 1000ms);
  ASSERT_TRUE(r1 && r2);
  EXPECT_EQ(r1->seq, 0);
  EXPECT_EQ(r2->seq, 0);
  EXPECT_FALSE(wait_msg<ml::MissionItemInt>(v, 400ms));
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "mission upload failed"));
  EXPECT_TRUE(
      detail_has(fleet, "agv1",
                 "timed out after item 0: no MISSION_REQUEST_INT or MISSION_ACK after 3 attempts"));
  // A new upload with no answer at all: 3 COUNTs, then the COUNT timeout.
  fleet.send_mission("agv1", route_mission());
  int counts = 0;
  while (wait_msg<ml::MissionCount>(v, 400ms)) ++counts;
  EXPECT_EQ(counts, 3);
  EXPECT_TRUE(detail_has(fleet, "agv1",
                         "MISSION_COUNT timed out: no MISSION_REQUEST_INT after 3 attempts"));
  request(v, 0);  // too late: nothing is sent any more
  EXPECT_FALSE(wait_msg<ml::MissionItemInt>(v, 300ms));
}

TEST_F(SourceFixture, MissionNackIsReportedByName) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_NO_FATAL_FAILURE(send_route_once_heard(fleet));
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  v.send({ml::MissionAck{255, 190, 0, 2, 0}});  // a FENCE ack: not this transfer's
  v.send({ml::MissionAck{254, 190, 4, 0, 0}});  // to another GCS: ignored
  mission_ack(v, ml::mission_result::kNoSpace);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "failed"));
  EXPECT_TRUE(
      detail_has(fleet, "agv1", "mission upload failed: refused: MAV_MISSION_NO_SPACE (4)"));
  // An accepted ACK before every item was requested is not a success.
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  request(v, 0);
  ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms));
  mission_ack(v, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "failed"));
  EXPECT_TRUE(
      detail_has(fleet, "agv1", "MISSION_ACK accepted after only 1 of 4 items were requested"));
}
TEST_F(SourceFixture, EngagedLeaderGoesAutoAfterTheUploadAndHoldOnStop) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->param[0], 1.0F);
  EXPECT_EQ(mode->param[1], 10.0F);  // ROVER_MODE AUTO
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "DO_SET_MODE(AUTO) accepted"));
  EXPECT_EQ(fleet.engagement("agv1"), Engagement::engaged);
  // A stop: the zero setpoint, and HOLD, since a vehicle in AUTO ignores setpoints.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);  // ROVER_MODE HOLD
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "stopped: DO_SET_MODE(HOLD) accepted"));
  fleet.stop("agv1");  // already in HOLD: no second mode change
  EXPECT_FALSE(v.wait_command(300ms, 176));
}

TEST_F(SourceFixture, StopWhileAutoIsUnacknowledgedStillAsksForHoldAndANewEngagementCancelsIt) {
  fleet.register_vehicles({mav("agv1", 1)});
  start(command_timing(0.2));
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(kOrigin);
  ASSERT_TRUE(heard(fleet, "agv1"));
  auto engage = [&] {
    fleet.engage("agv1");
    // DO_SET_MODE(GUIDED): HOLD retries sent before engage() are skipped over.
    ASSERT_TRUE(v.wait_frame(2000ms, [](const ml::Frame& fr) {
      const auto* c = std::get_if<ml::CommandLong>(&fr.message);
      return c && c->command == 176 && c->param[1] == 15.0F;
    }));
    v.ack(176, 0);
    ASSERT_TRUE(v.wait_command(2000ms, 400));
    v.ack(400, 0);
    ASSERT_TRUE(eventually([&] { return fleet.engagement("agv1") == Engagement::engaged; }));
  };
  engage();
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  ASSERT_EQ(mode->param[1], 10.0F);
  // The AUTO request is not answered (its ACK lost?): a stop must still end in HOLD.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);
  // Unanswered, HOLD is retried; a new engagement cancels it: after GUIDED + arm, no HOLD follows.
  engage();
  EXPECT_FALSE(v.wait_frame(800ms, [](const ml::Frame& fr) {
    const auto* c = std::get_if<ml::CommandLong>(&fr.message);
    return c && c->command == 176;
  }));
  EXPECT_EQ(detail_of(fleet, "agv1"), "HOLD disarmed");  // the previous mission state is gone
}

TEST_F(SourceFixture, MissionAutoRefusedIsReportedAndFollowersKeepTheirDetail) {
  fleet.register_vehicles({mav("agv1", 1, Autopilot::px4), mav("agv2", 2)});
  MavlinkSourceOptions o;
  o.offboard_prestream_s = 0.0;
  start(o);
  FakeVehicle v(source->port(), 1), f(source->port(), 2);
  v.heartbeat_with_origin(kOrigin, 12, 0, 1);
  f.heartbeat();
  ASSERT_TRUE(eventually(
      [&] { return !detail_of(fleet, "agv1").empty() && !detail_of(fleet, "agv2").empty(); }));
  ASSERT_NO_FATAL_FAILURE(engage_heard_agv1(fleet, v));
  const auto m = route_mission();
  fleet.send_mission("agv1", m);
  fleet.send_mission("agv2", m);
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  for (std::uint16_t seq = 0; seq < 3; ++seq) {
    request(v, seq);
    ASSERT_TRUE(wait_msg<ml::MissionItemInt>(v, 2000ms));
  }
  mission_ack(v, 0);
  auto mode = v.wait_command(2000ms, 176);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->param[1], 4.0F);  // PX4 main mode AUTO
  EXPECT_EQ(mode->param[2], 4.0F);  // sub mode MISSION
  v.ack(176, 2);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "refused"));
  EXPECT_TRUE(detail_has(fleet, "agv1",
                         "mission uploaded (3 items); DO_SET_MODE(AUTO.MISSION) refused: "
                         "MAV_RESULT_DENIED (2)"));
  EXPECT_TRUE(detail_has(fleet, "agv2", "its formation offset must be configured on the vehicle"));
  EXPECT_FALSE(wait_msg<ml::MissionCount>(f, 200ms));  // a follower gets no upload
}

TEST_F(SourceFixture, MissionBeforeAnyHeartbeatIsNotUploaded) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  fleet.send_mission("agv1", route_mission());
  EXPECT_TRUE(detail_has(fleet, "agv1", "mission not uploaded: no MAVLink HEARTBEAT"));
}

// ---- EKF origin for global mission items -----------------------------------------------------

TEST_F(SourceFixture, UnknownOriginIsRequestedAndTheUploadStartsWhenItArrives) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  // A HEARTBEAT, no GPS_GLOBAL_ORIGIN yet.
  ASSERT_NO_FATAL_FAILURE(hear_agv1_then_send_route(fleet, v));
  auto rq = wait_origin_request(v, 2000ms);
  ASSERT_TRUE(rq);
  EXPECT_EQ(rq->target_system, 1);
  EXPECT_EQ(rq->target_component, 1);
  EXPECT_EQ(rq->confirmation, 0);
  EXPECT_TRUE(detail_has(fleet, "agv1",
                         "waiting for the EKF origin (GPS_GLOBAL_ORIGIN) before the upload"));
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 200ms));  // nothing goes up without the origin
  const ml::GeoOrigin o{-353632610, 1491652300, 584000};
  v.send({ml::CommandAck{512, 0, 0, 0, 255, 190},
          ml::GpsGlobalOrigin{o.lat_e7, o.lon_e7, o.alt_mm, 0}});
  auto count = wait_msg<ml::MissionCount>(v, 2000ms);
  ASSERT_TRUE(count);
  EXPECT_EQ(count->count, 4);
  request(v, 2);
  auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(it);
  const auto want = ml::enu_to_global_e7(o, 3.0, 4.0);
  EXPECT_EQ(it->frame, ml::frame::kGlobalRelativeAltInt);
  EXPECT_EQ(it->x, want->lat_e7);
  EXPECT_EQ(it->y, want->lon_e7);
  EXPECT_FALSE(v.wait_command(300ms, 512));  // answered: no further request
}

TEST_F(SourceFixture, NoOriginFailsTheUploadWithANamedReasonAndNeverFallsBackToLocal) {
  fleet.register_vehicles({mav("agv1", 1)});
  start(command_timing(0.1, 2));
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_agv1_then_send_route(fleet, v));
  // The first request and two retries (confirmation 0, 1, 2); the vehicle says it has no origin.
  for (int k = 0; k < 3; ++k) {
    auto rq = wait_origin_request(v, 1000ms);
    ASSERT_TRUE(rq) << k;
    EXPECT_EQ(rq->confirmation, k);
    v.ack(512, 4);  // MAV_RESULT_FAILED
  }
  EXPECT_FALSE(wait_origin_request(v, 300ms));
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "failed"));
  EXPECT_EQ(detail_of(fleet, "agv1"),
            "HOLD disarmed; mission upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after 3 "
            "MAV_CMD_REQUEST_MESSAGE "
            "attempts; MAV_CMD_REQUEST_MESSAGE answered MAV_RESULT_FAILED (4) (global mission "
            "items need it: a GPS "
            "fix, or gps_origin in the scenario)");
  // Never a silent local-frame upload; an origin that arrives late starts nothing by itself, but
  // it is learned: the next mission goes up at once.
  v.send({ml::GpsGlobalOrigin{kOrigin.lat_e7, kOrigin.lon_e7, kOrigin.alt_mm, 0}});
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 300ms));
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 1000ms));
}

TEST_F(SourceFixture, InvalidOriginIsIgnored) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  v.heartbeat_with_origin(ml::GeoOrigin{950000000, 0, 0});  // 95° N: not a position
  ASSERT_NO_FATAL_FAILURE(send_route_once_heard(fleet));
  EXPECT_TRUE(wait_origin_request(v, 2000ms));  // still unknown: asked for
}

TEST_F(SourceFixture, ConfiguredOriginIsSetBeforeTheRequestAndTheVehiclesAnswerIsUsed) {
  fleet.register_vehicles({mav_configured_at_zurich()});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_agv1_then_send_route(fleet, v));
  // SET_GPS_GLOBAL_ORIGIN first, then the request, in one datagram.
  const auto dg = datagram_with<ml::SetGpsGlobalOrigin>(v, 2000ms);
  ASSERT_EQ(dg.size(), 2U);
  const auto& set = std::get<ml::SetGpsGlobalOrigin>(dg[0].message);
  EXPECT_EQ(set.latitude, 473977419);
  EXPECT_EQ(set.longitude, 85455938);
  EXPECT_EQ(set.altitude, 488000);
  EXPECT_EQ(set.target_system, 1);
  const auto& rq = std::get<ml::CommandLong>(dg[1].message);
  EXPECT_EQ(rq.command, 512);
  EXPECT_EQ(rq.param[0], 49.0F);
  EXPECT_TRUE(
      detail_has(fleet, "agv1",
                 "setting the EKF origin (SET_GPS_GLOBAL_ORIGIN lat 47.3977419 lon 8.5455938 "
                 "alt 488.000 m) before the upload"));
  // Unanswered: both again, after the command timeout.
  const auto again = datagram_with<ml::SetGpsGlobalOrigin>(v, 2000ms);
  ASSERT_EQ(again.size(), 2U);
  EXPECT_EQ(std::get<ml::CommandLong>(again[1].message).confirmation, 1);
  // The echo: the configured origin taken. The upload uses it and says nothing more.
  v.send({ml::GpsGlobalOrigin{473977419, 85455938, 488000, 0}});
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  ASSERT_TRUE(eventually([&] {
    return detail_of(fleet, "agv1") == "HOLD disarmed; mission uploaded (4 items)";
  })) << detail_of(fleet, "agv1");
}

TEST_F(SourceFixture, ConfiguredOriginNotTakenByTheVehicleTheVehiclesOwnIsUsedAndSaid) {
  fleet.register_vehicles({mav_configured_at_zurich()});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_agv1_then_send_route(fleet, v));
  ASSERT_TRUE(wait_msg<ml::SetGpsGlobalOrigin>(v, 2000ms));
  // The EKF already had an origin (from its GPS): it keeps it and reports that one.
  const ml::GeoOrigin own{-353632610, 1491652300, 584000};
  v.send({ml::GpsGlobalOrigin{own.lat_e7, own.lon_e7, own.alt_mm, 0}});
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  request(v, 2);
  auto it = wait_msg<ml::MissionItemInt>(v, 2000ms);
  ASSERT_TRUE(it);
  EXPECT_EQ(it->x,
            ml::enu_to_global_e7(own, 3.0, 4.0)->lat_e7);  // where the vehicle's local frame is
  EXPECT_EQ(it->y, ml::enu_to_global_e7(own, 3.0, 4.0)->lon_e7);
  EXPECT_TRUE(
      detail_has(fleet, "agv1",
                 "relative to the vehicle's own EKF origin (lat -35.3632610 lon 149.1652300 "
                 "alt 584.000 m), not the configured gps_origin"));
}

TEST_F(SourceFixture, StopWhileWaitingForTheOriginAbandonsTheMission) {
  fleet.register_vehicles({mav("agv1", 1)});
  start(command_timing(0.1));
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_agv1_then_send_route(fleet, v));
  ASSERT_TRUE(wait_origin_request(v, 2000ms));
  fleet.stop("agv1");
  EXPECT_TRUE(detail_has(fleet, "agv1", "mission upload abandoned: the vehicle was told to stop"));
  v.send({ml::GpsGlobalOrigin{kOrigin.lat_e7, kOrigin.lon_e7, kOrigin.alt_mm, 0}});
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 400ms));
}

TEST_F(SourceFixture, SendingTheMissionAgainReuploadsAndSwitchesToAutoAgain) {
  // What the run manager does after a watchdog pause (stop → HOLD) + resume, and at a rerun
  // (the leader still in AUTO): each send_mission is a full upload followed by AUTO.
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  auto upload_and_auto = [&](int round) {
    fleet.send_mission("agv1", route_mission());
    ASSERT_NO_FATAL_FAILURE(accept_route_upload(v)) << round;
    auto mode = v.wait_command(2000ms, 176);
    ASSERT_TRUE(mode) << round;
    EXPECT_EQ(mode->param[1], 10.0F) << round;  // AUTO
    v.ack(176, 0);
    ASSERT_TRUE(eventually([&] {
      return detail_of(fleet, "agv1") ==
             "HOLD disarmed; mission uploaded (4 items), DO_SET_MODE(AUTO) accepted";
    })) << round
        << ": " << detail_of(fleet, "agv1");
  };
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(1));
  // Pause: stop → HOLD.
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "stopped: DO_SET_MODE(HOLD) accepted"));
  // Resume: the same mission again, then a rerun while still in AUTO.
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(2));
  ASSERT_NO_FATAL_FAILURE(upload_and_auto(3));
  EXPECT_FALSE(v.wait_command(100ms, 512));  // the origin stays known across uploads
  // A stop after the re-upload still asks for HOLD (AUTO was accepted again).
  fleet.stop("agv1");
  auto hold2 = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold2);
  EXPECT_EQ(hold2->param[1], 4.0F);
}

// After a watchdog pause (stop → HOLD) the operator resumes: the uploaded mission goes on in
// AUTO, not uploaded again (the vehicle keeps its current item); an upload that the stop
// abandoned is started again.
TEST_F(SourceFixture, ResumeAfterAPauseGoesBackToAutoOrUploadsAnAbandonedMissionAgain) {
  fleet.register_vehicles({mav("agv1", 1)});
  start();
  FakeVehicle v(source->port(), 1);
  ASSERT_NO_FATAL_FAILURE(hear_and_engage_agv1(fleet, v));
  fleet.resume_mission("agv1");  // no mission yet: nothing
  EXPECT_FALSE(v.wait_command(200ms, 176));
  fleet.send_mission("agv1", route_mission());
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  ASSERT_TRUE(v.wait_command(2000ms, 176));
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "DO_SET_MODE(AUTO) accepted"));
  fleet.stop("agv1");
  auto hold = v.wait_command(2000ms, 176);
  ASSERT_TRUE(hold);
  EXPECT_EQ(hold->param[1], 4.0F);  // HOLD
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "DO_SET_MODE(HOLD) accepted"));
  fleet.resume_mission("agv1");
  auto again = v.wait_command(2000ms, 176);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->param[1], 10.0F);  // AUTO, with no new upload
  EXPECT_FALSE(wait_msg<ml::MissionCount>(v, 200ms));
  v.ack(176, 0);
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "mission resumed, DO_SET_MODE(AUTO) accepted"));
  fleet.resume_mission("agv1");  // already in AUTO: nothing more
  EXPECT_FALSE(v.wait_command(200ms, 176));

  // A stop in the middle of an upload abandons it; the resume uploads it again.
  fleet.send_mission("agv1", route_mission());
  ASSERT_TRUE(wait_msg<ml::MissionCount>(v, 2000ms));
  fleet.stop("agv1");
  ASSERT_TRUE(detail_comes_to_have(fleet, "agv1", "mission upload abandoned"));
  fleet.resume_mission("agv1");
  ASSERT_NO_FATAL_FAILURE(accept_route_upload(v));
  auto mode = v.wait_command(2000ms, 176);
  while (mode && mode->param[1] != 10.0F)
    mode = v.wait_command(2000ms, 176);  // past the stop's HOLD
  ASSERT_TRUE(mode);
}

}  // namespace
}  // namespace agv
