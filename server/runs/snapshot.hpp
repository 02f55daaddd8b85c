#pragma once
// What the network reads of the live worlds: the immutable Snapshot a run publishes after a step
// (vehicles, VFH+ histograms, lidar scans, the quantised grid, the worlds shown) and the JSON that
// REST and the live stream make of it. Building a Snapshot from a Simulator is the run manager's;
// this file owns the types, the grid's quantisation and RLE/base64 encoding, and the JSON.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/link/fleet.hpp"
#include "sim/simulator.hpp"

namespace agv {

/// The live occupancy grid, quantised: one byte per cell (certainty × 255, rounded), row-major.
struct GridSnapshot {
  std::uint64_t revision = 0;  ///< OccupancyGrid::revision() it was taken at (the ETag)
  std::string run_id;          ///< "" = the idle scenario's empty grid
  double resolution_m = 0.05;
  double origin_x_m = 0.0;
  double origin_y_m = 0.0;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> cells;
};

/// One vehicle's VFH+ histograms after the last step.
struct VfhSnapshot {
  std::string vehicle_id;
  std::optional<double> steering_rad;
  double target_rad = 0.0;
  std::vector<double> polar;
  std::vector<std::uint8_t> binary;
  std::vector<std::uint8_t> masked;
  /// The vehicle's last lidar scan: beam k at angle scan_angle_min_rad + k × scan_angle_step_rad
  /// (robot frame, as sim/lidar.cpp lays the beams out), range in m, NaN = no return.
  std::vector<float> scan_ranges;
  double scan_angle_min_rad = 0.0;
  double scan_angle_step_rad = 0.0;
  double scan_range_max_m = 0.0;
};

/// One world shown in a Snapshot: an active run (or the idle scenario, run_id ""). Its vehicles
/// are Snapshot::vehicles[first_vehicle, first_vehicle + vehicle_count).
struct RunView {
  std::string run_id;
  std::string status;  ///< "idle" or the run's status
  std::string scenario;
  double sim_time_s = 0.0;
  bool paused = false;
  std::size_t first_vehicle = 0;
  std::size_t vehicle_count = 0;
  /// The zones the world drives with (the scenario's, stored ones merged at dispatch); null =
  /// none. Shared by every snapshot of the run.
  std::shared_ptr<const std::vector<Zone>> zones;
};

/// What the worlds look like after one step (or idle). Immutable once published. Each run
/// simulates its own world (its scenario); several runs on disjoint vehicle sets are shown
/// together: `runs` lists them (oldest first) and the scalar fields below are the newest
/// active run's (or, with none active, the last one that ended, or the idle scenario).
struct Snapshot {
  std::uint64_t seq = 0;   ///< publish counter, strictly increasing
  std::string run_id;      ///< "" when idle
  std::string run_status;  ///< "idle" or the run's status
  std::string scenario;
  double sim_time_s = 0.0;
  std::int64_t wall_ms = 0;  ///< unix ms of the publish
  std::vector<VehicleState> vehicles;
  std::vector<VfhSnapshot> vfh;  ///< empty when idle
  std::shared_ptr<const GridSnapshot> grid;
  /// The run is paused by the watchdog (a vehicle lost) until the operator resumes or cancels.
  bool paused = false;
  /// What the Fleet knows about the external vehicles (source != sim) at the publish.
  std::vector<ExternalVehicleStatus> external;
  /// The worlds shown (at least one: the idle scenario when nothing ran yet).
  std::vector<RunView> runs;
  /// The run of vehicles[i] ("" = the idle scenario); nullptr when i is out of range.
  const RunView* run_of_vehicle(std::size_t i) const;
};

/// Vehicle i's VFH+ histograms and last lidar scan after the simulator's last step.
VfhSnapshot vfh_snapshot(const Simulator& sim, std::size_t i);
/// The grid quantised for snapshots and storage.
std::shared_ptr<GridSnapshot> quantise_grid(const OccupancyGrid& grid, const std::string& run_id);
/// The same from a view whose `certainty` points at a copy of the grid's cells.
std::shared_ptr<GridSnapshot> quantise_grid(const GridView& v, std::uint64_t revision,
                                            const std::string& run_id);
/// Run-length encoding of bytes as (count − 1, value) pairs, runs up to 256, then base64.
std::string rle_base64(const std::vector<std::uint8_t>& cells);
/// Inverse of rle_base64 (tests, clients); nullopt on malformed input.
std::optional<std::vector<std::uint8_t>> rle_base64_decode(const std::string& text);

/// The grid as REST and the stream show it (RLE + base64 cells, see docs/server.md).
nlohmann::json grid_json(const GridSnapshot& g);
/// JSON of one vehicle state (REST /vehicles and the live stream).
nlohmann::json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms,
                            const std::string& run_id);
/// The same for an external vehicle: source, link state, last seen, endpoint, engagement and
/// detail from the Fleet (`ext` null = a simulated vehicle: link "ok").
nlohmann::json vehicle_json(const VehicleState& v, std::int64_t last_seen_ms,
                            const std::string& run_id, const ExternalVehicleStatus* ext);
/// Every vehicle of a snapshot with its external status (REST /vehicles and the stream).
nlohmann::json snapshot_vehicles_json(const Snapshot& s);
/// The worlds of a snapshot (Snapshot::runs): run_id (null = idle), status, scenario, sim time,
/// paused, the ids of its vehicles and its zones (the zone JSON of docs/zones.md).
nlohmann::json runs_json(const Snapshot& s);

}  // namespace agv
