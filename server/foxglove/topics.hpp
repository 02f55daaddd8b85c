#pragma once
// The station's topics as Foxglove sees them: one list of topic names and schemas, and the
// functions that turn what a run records into those messages (JSON encoding, Foxglove's
// well-known schema names, so that the 3D, Plot, Map and Log panels draw without configuration).
// Both the MCAP export of a stored run and the live endpoint use these, so a file and the live
// station look the same. The topics: docs/foxglove.md.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "server/telemetry/sample.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

namespace agv::foxglove {

/// The schemas the topics use: Foxglove's well-known ones and our vehicle state.
enum class SchemaKind {
  frame_transforms,  ///< foxglove.FrameTransforms
  pose_in_frame,     ///< foxglove.PoseInFrame
  scene_update,      ///< foxglove.SceneUpdate
  grid,              ///< foxglove.Grid
  log,               ///< foxglove.Log
  laser_scan,        ///< foxglove.LaserScan
  vehicle_state,     ///< agv.VehicleState: every recorded quantity of a sample (kSampleColumns)
};

struct SchemaText {
  std::string_view name;         ///< e.g. "foxglove.Grid"
  std::string_view json_schema;  ///< JSON Schema (draft 2020-12 subset), encoding "jsonschema"
};
const SchemaText& schema(SchemaKind kind);

/// The frame everything is drawn in; each vehicle has a child frame named by its id.
inline constexpr std::string_view kWorldFrame = "world";

/// One topic: its name and the schema of its messages.
struct Topic {
  std::string name;
  SchemaKind schema;
};
// Topic names, in one place.
inline constexpr std::string_view kTransformsTopic = "/tf";
inline constexpr std::string_view kSceneTopic = "/scene";
inline constexpr std::string_view kGridTopic = "/grid";
inline constexpr std::string_view kEventsTopic = "/events";
std::string pose_topic(std::string_view vehicle_id);   ///< "/vehicles/<id>/pose"
std::string state_topic(std::string_view vehicle_id);  ///< "/vehicles/<id>/state"
std::string scan_topic(std::string_view vehicle_id);   ///< "/vehicles/<id>/scan" (live only)

/// What the scene draws of a world besides its vehicles: the static obstacles and the mission's
/// route (the leader's start, then its waypoints).
struct WorldScene {
  World world;
  std::vector<Vec2> route;
};
/// The scene of a scenario (its world and its mission's route).
WorldScene world_scene(const Scenario& s);

/// A vehicle as the scene draws it.
struct SceneVehicle {
  std::string id;
  double body_radius_m = 0.15;
  bool leader = false;
};

/// Foxglove's time: {sec, nsec} of nanoseconds since the unix epoch.
nlohmann::json stamp(std::uint64_t t_ns);
/// Milliseconds since the unix epoch as nanoseconds; 0 for a time not set (<= 0).
std::uint64_t unix_ms_to_ns(std::int64_t wall_ms);

/// Messages (t_ns: nanoseconds since the unix epoch, the message's time).
/// World → each vehicle of one recorded step.
nlohmann::json frame_transforms(std::uint64_t t_ns, const std::vector<SampleRow>& step);
nlohmann::json pose_in_frame(std::uint64_t t_ns, const SampleRow& row);
/// Every quantity of the sample (kSampleColumns) plus t_s and role; a follower-only column of a
/// non-follower is null, like the REST telemetry.
nlohmann::json vehicle_state(const SampleRow& row, std::string_view role);
/// The static world (walls, circles, polygons, bounds), the mission's route, and each vehicle's
/// body, drawn in the vehicle's frame so that it follows /tf. Sent once; its entities do not
/// expire. `id` names the world's entities apart ("idle" or the run id).
nlohmann::json scene_world(std::uint64_t t_ns, const WorldScene& scene,
                           const std::vector<SceneVehicle>& vehicles, std::string_view id = "run");
/// The formation of one step: each follower's slot and a link from the leader to it, plus the
/// dynamic obstacles where they are at `t_s`. Replaces the previous step's.
nlohmann::json scene_formation(std::uint64_t t_ns, double t_s, const World& world,
                               const std::vector<SampleRow>& step, std::string_view leader_id);
/// An occupancy grid: one uint8 field "certainty" (255 = 1.0), row-major from the cell whose
/// lower-left corner is at (origin_x_m, origin_y_m).
struct GridView {
  double resolution_m = 0.05;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  int width = 0;
  int height = 0;
  std::string_view cells;
};
nlohmann::json grid(std::uint64_t t_ns, const GridView& g);
/// A run event as a log line: level from its kind (collisions and failures are errors).
nlohmann::json log_line(std::uint64_t t_ns, std::string_view kind, std::string_view vehicle_id,
                        std::string_view other, std::string_view detail);

/// t_ns of a run time: the run's start (unix ms) plus t_s seconds, rounded to the ns.
std::uint64_t time_ns(std::int64_t start_unix_ms, double t_s);

}  // namespace agv::foxglove
