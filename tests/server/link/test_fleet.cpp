// The fleet table: registration, sender resolution, link states from the watchdog, commands
// through a commander, relay forwarding along the given edges only, bounded listings.
#include "server/link/fleet.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace agv {
namespace {

struct RecordingCommander : Commander {
  std::vector<std::string> log;
  void send_velocity(const std::string& id, const VelocityCommand& c) override {
    log.push_back("vel " + id + " " + std::to_string(c.v_mps));
  }
  void send_stop(const std::string& id) override { log.push_back("stop " + id); }
  void engage(const std::string& id) override { log.push_back("engage " + id); }
  void forward_state(const std::string& to, const std::string& from,
                     const ExternalPose& p) override {
    log.push_back("fwd " + from + "->" + to + " " + std::to_string(p.pose.x));
  }
  void send_mission(const std::string& id, const MissionSpec& m) override {
    log.push_back("mission " + id + " " + std::to_string(m.waypoints.size()));
  }
};

std::vector<ExternalVehicle> three() {
  std::vector<ExternalVehicle> v(4);
  v[0].spec.id = "agv1";
  v[0].spec.source = VehicleSource::mavlink;
  v[0].link.system_id = 1;
  v[1].spec.id = "agv2";
  v[1].spec.source = VehicleSource::json;  // body defaults to the id
  v[2].spec.id = "agv3";
  v[2].spec.source = VehicleSource::json;
  v[2].link.body = "rigid3";
  v[3].spec.id = "sim4";  // simulated: not in the fleet
  return v;
}

TEST(Fleet, ResolvesRegisteredSendersAndListsTheOthers) {
  Fleet f;
  f.register_vehicles(three());
  EXPECT_EQ(f.resolve({VehicleSource::mavlink, 1, ""}, "127.0.0.1:5000"), "agv1");
  EXPECT_EQ(f.resolve({VehicleSource::json, 0, "agv2"}, "127.0.0.1:5001"), "agv2");
  EXPECT_EQ(f.resolve({VehicleSource::json, 0, "rigid3"}, "127.0.0.1:5002"), "agv3");
  EXPECT_FALSE(f.resolve({VehicleSource::json, 0, "agv3"}, "127.0.0.1:5002"));  // name is the body
  EXPECT_FALSE(f.resolve({VehicleSource::mavlink, 7, ""}, "127.0.0.1:5003"));
  EXPECT_FALSE(f.resolve({VehicleSource::mavlink, 7, ""}, "127.0.0.1:5003"));
  EXPECT_FALSE(
      f.resolve({VehicleSource::json, 0, "sim4"}, "127.0.0.1:5004"));  // sim vehicles never
  EXPECT_EQ(f.endpoint("agv1"), "127.0.0.1:5000");
  const auto u = f.unregistered();
  ASSERT_EQ(u.size(), 3u);
  std::uint64_t sysid7 = 0;
  for (const auto& x : u)
    if (x.key.system_id == 7) sysid7 = x.datagrams;
  EXPECT_EQ(sysid7, 2u);
  EXPECT_EQ(f.vehicles().size(), 3u);
}

TEST(Fleet, LinkStateFollowsTheWatchdog) {
  Fleet f(WatchdogParams{0.5, 2.0});
  f.register_vehicles(three());
  const auto t0 = Fleet::Clock::now();
  EXPECT_EQ(f.link("agv1", t0), LinkState::unknown);
  ExternalPose p;
  p.rx_ns = Fleet::to_ns(t0);
  f.update_pose("agv1", p);
  using std::chrono::milliseconds;
  EXPECT_EQ(f.link("agv1", t0 + milliseconds(499)), LinkState::ok);
  EXPECT_EQ(f.link("agv1", t0 + milliseconds(500)), LinkState::stale);
  EXPECT_EQ(f.link("agv1", t0 + milliseconds(1999)), LinkState::stale);
  EXPECT_EQ(f.link("agv1", t0 + milliseconds(2000)), LinkState::lost);
  EXPECT_EQ(f.pose("agv1")->seq, 1u);
  f.update_pose("agv1", p);
  EXPECT_EQ(f.pose("agv1")->seq, 2u);
  f.update_pose("nobody", p);  // ignored
  EXPECT_EQ(f.pose_updates(), 2u);
}

TEST(Fleet, CommandsGoThroughTheSourcesCommander) {
  Fleet f;
  f.register_vehicles(three());
  RecordingCommander json;
  EXPECT_FALSE(f.command("agv2", {0.5, 0.0, 0.5}));  // no commander yet
  f.set_commander(VehicleSource::json, &json);
  EXPECT_TRUE(f.command("agv2", {0.5, 0.0, 0.5}));
  EXPECT_FALSE(f.command("agv1", {0.5, 0.0, 0.5}));  // mavlink has none
  EXPECT_FALSE(f.command("sim4", {0.5, 0.0, 0.5}));
  EXPECT_TRUE(f.stop("agv3"));
  EXPECT_TRUE(f.engage("agv3"));
  EXPECT_EQ(f.engagement("agv3"), Engagement::pending);
  f.set_engagement("agv3", Engagement::engaged, "ready");
  EXPECT_EQ(f.engagement("agv3"), Engagement::engaged);
  MissionSpec m;
  m.waypoints = {{1, 2}, {3, 4}};
  EXPECT_TRUE(f.send_mission("agv2", m));
  EXPECT_EQ(json.log, (std::vector<std::string>{"vel agv2 0.500000", "stop agv3", "engage agv3",
                                                "mission agv2 2"}));
  f.set_commander(VehicleSource::json, nullptr);
  EXPECT_FALSE(f.command("agv2", {}));
}

TEST(Fleet, RelayForwardsAlongTheGivenEdgesOnly) {
  Fleet f;
  f.register_vehicles(three());
  RecordingCommander json, mav;
  f.set_commander(VehicleSource::json, &json);
  f.set_commander(VehicleSource::mavlink, &mav);
  f.set_relay_edges({{"agv2", "agv1"}, {"agv3", "agv2"}});  // chain agv1 → agv2 → agv3
  ExternalPose p;
  p.pose.x = 1;
  f.update_pose("agv1", p);
  p.pose.x = 2;
  f.update_pose("agv2", p);
  p.pose.x = 3;
  f.update_pose("agv3", p);
  EXPECT_EQ(json.log,
            (std::vector<std::string>{"fwd agv1->agv2 1.000000", "fwd agv2->agv3 2.000000"}));
  EXPECT_TRUE(mav.log.empty());
  f.set_relay_edges({});
  f.update_pose("agv1", p);
  EXPECT_EQ(json.log.size(), 2u);
}

/// Blocks in forward_state / send_velocity until released, recording when it returned.
struct SlowCommander : RecordingCommander {
  std::atomic<bool> entered{false}, finished{false}, go{false};
  void block() {
    entered = true;
    while (!go) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    finished = true;
  }
  void forward_state(const std::string&, const std::string&, const ExternalPose&) override {
    block();
  }
  void send_velocity(const std::string&, const VelocityCommand&) override { block(); }
};

TEST(Fleet, RemovingACommanderWaitsForCallsInFlight) {
  // A source shutting down removes its commander and then destroys it; another thread may be
  // inside one of its methods at that moment (relay forwarding, a command from the run thread).
  // set_commander(nullptr) returns only after that call has returned.
  for (const bool relay : {true, false}) {
    Fleet f;
    f.register_vehicles(three());
    SlowCommander json;
    f.set_commander(VehicleSource::json, &json);
    f.set_relay_edges({{"agv2", "agv1"}});
    std::thread caller([&] {
      if (relay) {
        f.update_pose("agv1", ExternalPose{});  // forwards to agv2 (json)
      } else {
        f.command("agv2", {0.1, 0.0, 0.5});
      }
    });
    while (!json.entered) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::atomic<bool> removed{false};
    std::thread remover(
        [&] {
          f.set_commander(VehicleSource::json, nullptr);
          removed = true;
          EXPECT_TRUE(json.finished)
              << "set_commander returned while a call was still inside the commander";
        });
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    EXPECT_FALSE(removed) << "relay " << relay;  // still waiting
    json.go = true;
    caller.join();
    remover.join();
    EXPECT_TRUE(removed);
    // Gone from the table: no new call reaches it.
    EXPECT_FALSE(f.command("agv2", {0.1, 0.0, 0.5}));
  }
}

TEST(Fleet, WaitForPoseWakesOnUpdateAndOnInterrupt) {
  Fleet f;
  f.register_vehicles(three());
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    f.update_pose("agv2", {});
  });
  const auto seen = f.wait_for_pose(0, Fleet::Clock::now() + std::chrono::seconds(5));
  t.join();
  EXPECT_EQ(seen, 1u);
  std::thread t2([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    f.interrupt();
  });
  const auto start = Fleet::Clock::now();
  EXPECT_EQ(f.wait_for_pose(1, start + std::chrono::seconds(5)), 1u);
  t2.join();
  EXPECT_LT(Fleet::Clock::now() - start, std::chrono::seconds(4));
}

TEST(Fleet, ReRegistrationKeepsWhatWasHeardOfTheSameVehicle) {
  Fleet f;
  f.register_vehicles(three());
  ExternalPose p;
  p.pose.y = 4;
  f.update_pose("agv1", p);
  f.register_vehicles(three());
  ASSERT_TRUE(f.pose("agv1"));
  EXPECT_EQ(f.pose("agv1")->pose.y, 4);
  auto changed = three();
  changed[0].link.system_id = 9;  // another vehicle under the same id
  f.register_vehicles(changed);
  EXPECT_FALSE(f.pose("agv1"));
}

TEST(Fleet, ListingsAndCountersAreBounded) {
  Fleet f;
  for (int i = 0; i < 1000; ++i) {
    const std::string ep = "10.0.0.1:" + std::to_string(1000 + i);
    f.resolve({VehicleSource::mavlink, i % 250 + 1, ""}, ep);
    f.count_malformed(VehicleSource::mavlink, ep, "bad crc");
  }
  EXPECT_EQ(f.unregistered().size(), Fleet::kMaxListed);
  EXPECT_EQ(f.counters().size(), Fleet::kMaxListed);
  EXPECT_EQ(f.listing_overflow(), 2 * (1000 - Fleet::kMaxListed));
}

TEST(TokenBucket, AdmitsTheBurstThenTheRate) {
  TokenBucket b(10.0, 5.0);
  int admitted = 0;
  for (int i = 0; i < 20; ++i) admitted += b.admit(0.0) ? 1 : 0;
  EXPECT_EQ(admitted, 5);       // the burst
  EXPECT_FALSE(b.admit(0.05));  // half a token refilled
  EXPECT_TRUE(b.admit(0.1));    // one token after 0.1 s at 10 Hz
  admitted = 0;
  for (int i = 1; i <= 100; ++i)
    admitted += b.admit(0.1 + i * 0.01) ? 1 : 0;  // 1 s at 100 Hz offered
  EXPECT_NEAR(admitted, 10, 1);                   // 10 Hz sustained
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

// Pose listeners: offered every registered pose of a datagram at once, outside the lock; a taken
// pose does not wake wait_for_pose, a declined one does; removal waits for a call in flight.
TEST(FleetListener, OffersPosesTakesOrDeclinesAndRemovalWaitsForCallsInFlight) {
  Fleet f;
  ExternalVehicle a, b;
  a.spec.id = "a";
  a.spec.source = VehicleSource::json;
  a.link.body = "a";
  b = a;
  b.spec.id = b.link.body = "b";
  f.register_vehicles({a, b});
  std::vector<std::vector<std::string>> calls;
  std::atomic<bool> take{true};
  const std::uint64_t t = f.add_pose_listener([&](const std::vector<std::string>& ids) {
    calls.push_back(ids);
    EXPECT_TRUE(f.pose(ids.front()).has_value());  // stored before it is offered; no lock held
    return take.load();
  });
  f.update_poses({{"a", ExternalPose{}}, {"nobody", ExternalPose{}}, {"b", ExternalPose{}}});
  ASSERT_EQ(calls.size(), 1u);
  EXPECT_EQ(calls[0],
            (std::vector<std::string>{"a", "b"}));  // one call, unregistered ones left out
  EXPECT_EQ(f.pose_updates(), 2u);
  f.update_pose("nobody", ExternalPose{});
  EXPECT_EQ(calls.size(), 1u);  // nothing registered: nothing offered

  // Declined: a waiter is woken at once (well before its 5 s deadline).
  take = false;
  std::uint64_t seen = f.pose_updates();
  std::thread poser([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    f.update_pose("a", ExternalPose{});
  });
  const auto t0 = std::chrono::steady_clock::now();
  seen = f.wait_for_pose(seen, Fleet::Clock::now() + std::chrono::seconds(5));
  poser.join();
  EXPECT_EQ(seen, 3u);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(4));
  // Taken: the waiter sleeps to its deadline (no wake-up for a pose already handled).
  take = true;
  std::thread poser2([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    f.update_pose("a", ExternalPose{});
  });
  const std::uint64_t after =
      f.wait_for_pose(seen, Fleet::Clock::now() + std::chrono::milliseconds(300));
  poser2.join();
  EXPECT_EQ(after, 4u);  // the update is counted, seen at the deadline
  f.remove_pose_listener(t);

  // Removal waits until a call in flight has returned.
  std::atomic<bool> inside{false}, release{false}, removed{false};
  const std::uint64_t t2 = f.add_pose_listener([&](const std::vector<std::string>&) {
    inside = true;
    while (!release) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return true;
  });
  std::thread poser3([&] { f.update_pose("b", ExternalPose{}); });
  while (!inside) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::thread remover([&] {
    f.remove_pose_listener(t2);
    removed = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_FALSE(removed.load());
  release = true;
  remover.join();
  poser3.join();
  EXPECT_TRUE(removed.load());
  const std::size_t before = calls.size();
  f.update_pose("b", ExternalPose{});  // no listener left
  EXPECT_EQ(calls.size(), before);
}

}  // namespace
}  // namespace agv
