// agv-station vehicle: the options checked, the emulator of the protocol run, the report.
#include "server/emulator/vehicle_command.hpp"

#include <csignal>
#include <fstream>
#include <iostream>

#include "server/core/file_paths.hpp"
#include "server/link/json/json_udp.hpp"

namespace agv {

namespace {
volatile std::sig_atomic_t g_stop_requested = 0;
void on_stop_signal(int) { g_stop_requested = 1; }
}  // namespace

StopSignals::StopSignals() {
  g_stop_requested = 0;
  old_int_ = std::signal(SIGINT, on_stop_signal);
  old_term_ = std::signal(SIGTERM, on_stop_signal);
}

StopSignals::~StopSignals() {
  std::signal(SIGINT, old_int_);
  std::signal(SIGTERM, old_term_);
}

bool StopSignals::requested() { return g_stop_requested != 0; }

int write_vehicle_report(const std::string& path, const nlohmann::json& report) {
  std::ofstream out(path);
  out << report.dump(2) << "\n";
  if (!out) {
    std::cerr << "agv-station vehicle: cannot write " << path << "\n";
    return 1;
  }
  return 0;
}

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
  std::string host;
  unsigned short port = 0;
  if (!options.gcs.empty() &&
      !json_udp::split_host_port(options.gcs, &host, &port, /*allow_zero=*/false)) {
    std::cerr << "agv-station vehicle: --gcs must be HOST:PORT with a port 1..65535, got "
              << options.gcs << "\n";
    return 2;
  }
  if (!options.report_path.empty()) {  // told now, not after the run
    if (const Status writable = check_output_file(options.report_path); !writable) {
      std::cerr << "agv-station vehicle: --report " << writable.problem().detail << "\n";
      return 2;
    }
  }
  switch (options.protocol) {
    case VehicleSource::mavlink:
      return run_mavlink_vehicle(options);
    case VehicleSource::json:
      return run_json_vehicle(options);
    case VehicleSource::vda5050:
      std::cerr << "agv-station vehicle: VDA 5050 vehicles are not emulated here; run a VDA 5050 "
                   "vehicle of its own (tests/vda5050 uses npm vda-5050-lib's VirtualAgvAdapter)\n";
      return 2;
    case VehicleSource::sim:
      break;
  }
  std::cerr << "agv-station vehicle: --protocol must be mavlink or json\n";
  return 2;
}

}  // namespace agv
