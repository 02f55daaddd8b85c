#pragma once
// `agv-station vfh --cases FILE.jsonl`: runs VFH+ cases in the golden JSON-lines format
// (tests/data/vfh-golden/README.md) and prints what our controller returns, one line per case.
#include <iosfwd>

#include "control/vfh.hpp"

namespace agv {

/// Reads one case per line from `in` (the golden format; `expect` is ignored), runs its steps on
/// one fresh Vfh of the given variant and writes
///   {"id": ..., "steps": [{"steering": number|null, "polar": [...], "binary": [...],
///                          "masked": [...]}, ...]}
/// per case to `out`. A line that is not valid JSON, misses a field, has a wrong type or an
/// invalid configuration is reported on `err` with its line number and JSON path and skipped.
/// Blank lines are ignored. Returns 0 when every line ran, 2 (bad input, like every sub-command)
/// when any line failed or there was no case at all.
int run_vfh_cases(std::istream& in, std::ostream& out, std::ostream& err,
                  VfhVariant variant = VfhVariant::matlab);

/// Limits on one case, so that hostile input cannot make a step arbitrarily slow.
inline constexpr std::size_t kVfhCasesMaxReadings = 65536;  ///< per step
inline constexpr std::size_t kVfhCasesMaxSteps = 100000;    ///< per case
inline constexpr int kVfhCasesMaxDepth = 16;                ///< JSON nesting per line

}  // namespace agv
