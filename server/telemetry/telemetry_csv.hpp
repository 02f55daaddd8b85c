#pragma once
// CSV telemetry: one row per vehicle per control tick, enough to redraw the paper's figures.
#include <ostream>

#include "sim/simulator.hpp"

namespace agv {

/// Header row with units.
void write_telemetry_csv_header(std::ostream& os);
/// One row per vehicle for the simulator's current state.
void write_telemetry_csv_rows(std::ostream& os, const Simulator& sim);

}  // namespace agv
