// Placeholder until the json emulator lands (issue 5, in progress this session): says so.
#include <iostream>

#include "server/vehicle_command.hpp"

namespace agv {

int run_json_vehicle(const VehicleOptions&) {
  std::cerr << "agv-station vehicle: the json emulator is not built yet\n";
  return 2;
}

}  // namespace agv
