#pragma once
// CSV telemetry: one row per vehicle per control tick, enough to redraw the paper's figures.
// The columns are kSampleColumns (server/telemetry/sample.hpp), the same as the stored samples.
#include <ostream>
#include <string>

#include "server/telemetry/sample.hpp"
#include "sim/simulator.hpp"

namespace agv {

/// The row recorded for vehicle state `s` at time t_s of run `run_id`.
SampleRow sample_of(const std::string& run_id, double t_s, const VehicleState& s);

/// Header row.
void write_telemetry_csv_header(std::ostream& os);
/// One row per vehicle for the simulator's current state.
void write_telemetry_csv_rows(std::ostream& os, const Simulator& sim);

}  // namespace agv
