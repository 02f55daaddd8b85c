#include "server/scenario/station_scenario.hpp"

namespace agv {

const char* to_string(Autopilot a) { return enum_name(kAutopilotNames, a, "ardupilot"); }

std::optional<Autopilot> parse_autopilot(std::string_view t) {
  return enum_parse(kAutopilotNames, t);
}

std::string ExternalVehicle::body_name() const {
  if (spec.source == VehicleSource::vda5050) return link.manufacturer + "/" + link.serial_number;
  return link.body.empty() ? spec.id : link.body;
}

VehicleLink StationScenario::link_of(std::string_view id) const {
  const auto it = links.find(id);
  return it == links.end() ? VehicleLink{} : it->second;
}

std::vector<ExternalVehicle> StationScenario::external_vehicles() const {
  std::vector<ExternalVehicle> out;
  for (const VehicleSpec& v : vehicles)
    if (v.source != VehicleSource::sim) {
      VehicleLink l = link_of(v.id);
      std::string map = l.map_id.empty() ? world.map_name : l.map_id;
      out.push_back({v, std::move(l), std::move(map)});
    }
  return out;
}

}  // namespace agv
