#pragma once
// The runs tests' fixture (test_fleet_runs.cpp, test_run_vehicle_errors.cpp): fake external
// vehicles behind one protocol, an in-process Commander whose thread integrates the commanded
// velocities (control/kinematics) and feeds poses into the Fleet at 50 Hz, as the UDP sources
// would, and a test::ApiEnv whose run manager has a Fleet.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "control/kinematics.hpp"
#include "server/link/fleet.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv::test {

using json = nlohmann::json;
using namespace std::chrono_literals;

/// Fake vehicles behind one protocol: each integrates its last command (zero after the ttl, like
/// the emulators) and streams its pose at 50 Hz unless told to go silent.
class FakeVehicles : public Commander {
 public:
  struct Vehicle {
    Pose2 pose{};
    VelocityCommand cmd{};
    Fleet::Clock::time_point cmd_at{};
    bool streaming = true;
    bool autonomous = false;  ///< relay leader: drives itself to the mission's last waypoint
    Vec2 goal{};
    int velocity_cmds = 0;
    int stops = 0;
    int missions = 0;
    int resumes = 0;
    int fences = 0;                             ///< send_fence calls
    std::size_t fence_zones = 0;                ///< zones the last one was given
    int cancels = 0;                            ///< cancel_order calls
    std::map<std::string, int> forwarded_from;  ///< relay: states received, by sender
    Fleet::Clock::time_point pose_at{};         ///< when its last pose went into the Fleet
    bool awaiting_command = false;              ///< no command since that pose yet
  };

  FakeVehicles(Fleet& fleet, VehicleSource source, std::map<std::string, Pose2> start)
      : fleet_(fleet), source_(source) {
    for (auto& [id, p] : start) vehicles_[id].pose = p;
  }
  ~FakeVehicles() override {
    stop_thread();
    fleet_.set_commander(source_, nullptr);
  }

  void start_thread() {
    running_ = true;
    thread_ = std::thread([this] { loop(); });
  }
  void stop_thread() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }

  // Commander
  void send_velocity(const std::string& id, const VelocityCommand& c) override {
    std::lock_guard lock(mutex_);
    Vehicle& v = vehicles_[id];
    v.cmd = c;
    v.cmd_at = Fleet::Clock::now();
    ++v.velocity_cmds;
    if (v.awaiting_command) {  // pose in → command out, in-process (no sockets)
      latencies_us_.push_back(
          std::chrono::duration<double, std::micro>(v.cmd_at - v.pose_at).count());
      v.awaiting_command = false;
      // Decided on the thread that delivered the pose (the Fleet's pose listener), or not.
      ++(std::this_thread::get_id() == thread_.get_id() ? answered_inline_ : answered_elsewhere_);
    }
  }
  void send_stop(const std::string& id) override {
    std::lock_guard lock(mutex_);
    Vehicle& v = vehicles_[id];
    v.cmd = {};
    v.cmd_at = Fleet::Clock::now();
    v.autonomous = false;
    ++v.stops;
  }
  void engage(const std::string& id) override {
    if (fail_engage_ == id) {
      fleet_.set_engagement(id, Engagement::failed, "COMMAND_ACK denied (fake)");
    } else {
      fleet_.set_engagement(id, Engagement::engaged, "fake: engaged");
    }
  }
  /// Takes the fence at once, or refuses it for the vehicle fail_fence_.
  void send_fence(const std::string& id, const std::vector<Zone>& zones) override {
    {
      std::lock_guard lock(mutex_);
      ++vehicles_[id].fences;
      vehicles_[id].fence_zones = zones.size();
    }
    fleet_.set_fence(id, id == fail_fence_ ? FenceStatus{FenceState::failed,
                                                         "fence upload failed: refused: "
                                                         "MAV_MISSION_NO_SPACE (4)"}
                                           : FenceStatus{FenceState::uploaded, "fence uploaded"});
  }
  void forward_state(const std::string& to, const std::string& from, const ExternalPose&) override {
    std::lock_guard lock(mutex_);
    ++vehicles_[to].forwarded_from[from];
  }
  void send_mission(const std::string& id, const MissionSpec& m) override {
    std::lock_guard lock(mutex_);
    Vehicle& v = vehicles_[id];
    ++v.missions;
    v.autonomous = true;
    v.goal = m.waypoints.back();
  }

  void resume_mission(const std::string& id) override {
    std::lock_guard lock(mutex_);
    ++vehicles_[id].resumes;
    vehicles_[id].autonomous = true;
  }

  void cancel_order(const std::string& id) override {
    std::lock_guard lock(mutex_);
    ++vehicles_[id].cancels;
  }

  Vehicle get(const std::string& id) {
    std::lock_guard lock(mutex_);
    return vehicles_[id];
  }
  void set_streaming(const std::string& id, bool on) {
    std::lock_guard lock(mutex_);
    vehicles_[id].streaming = on;
  }
  std::vector<double> latencies_us() {
    std::lock_guard lock(mutex_);
    return latencies_us_;
  }
  /// Poses answered by a command sent on this fake's own thread (inside its update_pose) / on
  /// another.
  std::pair<int, int> answered_inline_elsewhere() {
    std::lock_guard lock(mutex_);
    return {answered_inline_, answered_elsewhere_};
  }
  std::string fail_engage_;
  std::string fail_fence_;

 private:
  void loop() {
    const DriveParams drive{};
    const double dt = 0.02;
    auto next = Fleet::Clock::now();
    // Each vehicle's datagrams come from its own endpoint (resolve learns it).
    int port = 40001;
    for (auto& [id, v] : vehicles_) {
      SenderKey k;
      k.source = source_;
      k.body = id;
      fleet_.resolve(k, "127.0.0.1:" + std::to_string(port++));
    }
    while (running_) {
      next += std::chrono::milliseconds(20);
      std::vector<std::pair<std::string, ExternalPose>> out;
      {
        std::lock_guard lock(mutex_);
        const auto now = Fleet::Clock::now();
        for (auto& [id, v] : vehicles_) {
          Twist t{};
          if (v.autonomous) {  // its own (crude) control: straight at the goal
            const Vec2 d = v.goal - v.pose.position();
            if (norm(d) > 0.1) t = {0.5, 0.0};
          } else if (std::chrono::duration<double>(now - v.cmd_at).count() <= v.cmd.ttl_s) {
            t = {v.cmd.v_mps, v.cmd.omega_radps};
          }
          t = saturate(t, drive);
          v.pose = integrate(v.pose, t, dt);
          if (v.streaming) {
            ExternalPose p;
            p.pose = v.pose;
            p.velocity = t;
            p.has_velocity = true;
            out.emplace_back(id, p);
          }
        }
      }
      for (auto& [id, p] : out) {
        {
          std::lock_guard lock(mutex_);
          vehicles_[id].pose_at = Fleet::Clock::now();
          vehicles_[id].awaiting_command = true;
        }
        fleet_.update_pose(id, p);  // outside our lock: may call forward_state
      }
      std::this_thread::sleep_until(next);
    }
  }

  Fleet& fleet_;
  VehicleSource source_;
  std::mutex mutex_;
  std::map<std::string, Vehicle> vehicles_;
  std::vector<double> latencies_us_;
  int answered_inline_ = 0, answered_elsewhere_ = 0;
  std::atomic<bool> running_{false};
  std::thread thread_;
};

inline json scenario_doc(const std::string& name) {
  std::ifstream in(std::string(AGV_SCENARIO_DIR) + "/" + name + ".json", std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return json::parse(s.str());
}

// Start poses near the triangle slots (d = 1.5 m: (-1.299, ±0.75) behind the leader), so that a
// real-time run is a few seconds, not the 46 s of the full paper mission.
inline const std::map<std::string, Pose2> kNearSlots = {
    {"agv1", {0.0, 0.0, 0.0}}, {"agv2", {-1.3, 0.75, 0.0}}, {"agv3", {-1.3, -0.75, 0.0}}};

/// paper_json with the vehicles at kNearSlots; `sim_ids` are made simulated.
inline json near_slots_doc(const std::string& name, const std::vector<std::string>& sim_ids = {}) {
  json d = scenario_doc("paper_json");
  d["name"] = name;
  for (auto& v : d["vehicles"]) {
    const Pose2 p = kNearSlots.at(v["id"].get<std::string>());
    v["pose"] = {p.x, p.y, p.theta};
    if (std::find(sim_ids.begin(), sim_ids.end(), v["id"].get<std::string>()) != sim_ids.end()) {
      v["source"] = "sim";
      v.erase("body");
    }
  }
  d["mission"]["waypoints"] = json::array({json::array({3.0, 0.0})});
  d["params"]["sim"] = {{"settle_time_s", 3.0}, {"duration_s", 20.0}};
  return d;
}

inline bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return pred();
}

/// Holds the Fleet so that it is built before and destroyed after the run manager using it.
struct FleetHolder {
  Fleet fleet;
};

/// test::ApiEnv (store, writer, run manager, router) whose run manager has a Fleet; default
/// scenario paper_json.
struct FleetEnv : FleetHolder, test::ApiEnv {
  FleetEnv()
      : ApiEnv(0.0 /* ignored by runs with external vehicles: they run at 1 */, 2000,
               [this](RunManagerOptions& ro) {
                 ro.default_scenario_path = std::string(AGV_SCENARIO_DIR) + "/paper_json.json";
                 ro.fleet = &fleet;
                 ro.engage_timeout_s = 2.0;
               }) {}
  /// Stores `doc` as a scenario and dispatches it; returns the run id.
  std::string dispatch(const json& doc, json mission = json::object()) {
    EXPECT_TRUE(runs->put_scenario(doc["name"], doc).ok());
    mission["scenario"] = doc["name"];
    const ApiResponse r = call("POST", "/api/v1/runs", json{{"mission", mission}}.dump());
    EXPECT_EQ(r.status, 202) << r.body;
    return body_json(r)["id"].get<std::string>();
  }
  std::vector<LiveEvent> events(const std::string& run_id, const std::string& kind) const {
    std::vector<LiveEvent> out;
    for (const LiveEvent& e : runs->events_since(0, 100000))
      if (e.run_id == run_id && e.kind == kind) out.push_back(e);
    return out;
  }
};

/// A FleetEnv whose json vehicles are FakeVehicles starting at `start`, commanding them and
/// streaming their poses; the vehicle `fail_engage` refuses to be engaged.
struct FakeFleetEnv : FleetEnv {
  FakeVehicles fake;
  explicit FakeFleetEnv(std::map<std::string, Pose2> start = kNearSlots,
                        std::string fail_engage = "")
      : fake(fleet, VehicleSource::json, std::move(start)) {
    fake.fail_engage_ = std::move(fail_engage);
    fleet.set_commander(VehicleSource::json, &fake);
    fake.start_thread();
  }
};

}  // namespace agv::test
