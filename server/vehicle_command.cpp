#include "server/vehicle_command.hpp"

#include <iostream>

namespace agv {

int run_vehicle(const VehicleOptions& options) {
  if (options.ids.empty()) {
    std::cerr << "agv-station vehicle: --id is required\n";
    return 2;
  }
  if (options.ids.size() > 1 && !(options.protocol == VehicleSource::json && options.mocap)) {
    std::cerr << "agv-station vehicle: several --id need --protocol json --mocap\n";
    return 2;
  }
  if (options.poses.size() > options.ids.size()) {
    std::cerr << "agv-station vehicle: more --pose than --id\n";
    return 2;
  }
  if (!(options.rate_hz > 0.0 && options.rate_hz <= 1000.0)) {
    std::cerr << "agv-station vehicle: --rate-hz must be in (0, 1000]\n";
    return 2;
  }
  if (const auto problems = options.drive.validate(); !problems.empty()) {
    std::cerr << "agv-station vehicle: " << problems.front() << "\n";
    return 2;
  }
  switch (options.protocol) {
    case VehicleSource::mavlink: return run_mavlink_vehicle(options);
    case VehicleSource::json: return run_json_vehicle(options);
    case VehicleSource::sim: break;
  }
  std::cerr << "agv-station vehicle: --protocol must be mavlink or json\n";
  return 2;
}

}  // namespace agv
