#pragma once
// The scenario as the station runs it: the simulator's Scenario (sim/scenario.hpp: the world, the
// vehicles, the mission, the parameters) plus how the station reaches each vehicle it does not
// simulate (its MAVLink system id and autopilot, its JSON body name, its EKF origin, its VDA 5050
// manufacturer and serial number). sim/ knows
// only that a vehicle's pose comes from outside (VehicleSource); the link facts live here, in
// the station, so that the simulator does not depend on the protocols.
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "control/enum_names.hpp"
#include "sim/scenario.hpp"

namespace agv {

/// The MAVLink autopilot family (arming and mode rules differ, docs/mavlink.md).
enum class Autopilot { ardupilot, px4 };
inline constexpr EnumName<Autopilot> kAutopilotNames[] = {{Autopilot::ardupilot, "ardupilot"},
                                                          {Autopilot::px4, "px4"}};
const char* to_string(Autopilot a);  ///< "ardupilot" | "px4"
std::optional<Autopilot> parse_autopilot(std::string_view text);

/// A geodetic point: a MAVLink vehicle's EKF origin (where its local NED (0, 0, 0) is).
struct GpsOrigin {
  double lat_deg = 0.0;  ///< [deg] WGS84, −90..90
  double lon_deg = 0.0;  ///< [deg] WGS84, −180..180
  double alt_m = 0.0;    ///< [m] above mean sea level
  bool operator==(const GpsOrigin&) const = default;
};

/// How the station reaches one external vehicle (scenario keys of docs/scenarios.md).
struct VehicleLink {
  int system_id = 0;   ///< mavlink: MAVLink system id 1..255 (keys the vehicle)
  std::string body{};  ///< json: body/vehicle name in pose packets ("" = the vehicle id)
  Autopilot autopilot = Autopilot::ardupilot;  ///< mavlink only
  /// mavlink only: the EKF origin the station sets (SET_GPS_GLOBAL_ORIGIN) before a mission upload
  /// when the vehicle reports none (indoors, no GPS). Unset: the vehicle's own origin is required.
  std::optional<GpsOrigin> gps_origin{};
  /// vda5050 only: the `manufacturer` and `serialNumber` levels of the vehicle's MQTT topics
  /// (`uagv/v2/{manufacturer}/{serial_number}/state`); both required, non-empty, no '/', '+', '#'.
  std::string manufacturer{};
  std::string serial_number{};
  /// vda5050 only: the VDA 5050 `mapId` the vehicle drives on ("" = the world's map name): its
  /// positions must be on it and the nodes of its orders carry it (docs/vda5050.md).
  std::string map_id{};
  bool operator==(const VehicleLink&) const = default;
};

/// A vehicle the station does not simulate: what sim/ knows of it and how it is reached.
struct ExternalVehicle {
  VehicleSpec spec;
  VehicleLink link;
  /// The map the vehicle's reported positions must be on and its orders' nodes name (VDA 5050
  /// `mapId`, docs/vda5050.md): its link's map_id, else the scenario world's map name
  /// (World::map_name); "" = none named.
  std::string map_name{};
  /// The name its JSON pose packets carry: link.body, or the id when that is empty; for a VDA 5050
  /// vehicle "{manufacturer}/{serial_number}" (its topic levels, unique per broker).
  std::string body_name() const;
};

struct StationScenario : Scenario {
  /// By vehicle id; only vehicles whose source is not sim have one (absent = the defaults).
  std::map<std::string, VehicleLink, std::less<>> links;

  /// The link of vehicle `id` (the defaults when it has none).
  VehicleLink link_of(std::string_view id) const;
  /// The vehicles whose source is not sim, in scenario order, with their links.
  std::vector<ExternalVehicle> external_vehicles() const;
};

}  // namespace agv
