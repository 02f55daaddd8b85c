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
    if (v.source != VehicleSource::sim) out.push_back({v, link_of(v.id), world.map_name});
  return out;
}

}  // namespace agv
