// libFuzzer target: arbitrary bytes as a scenario file into the loader (parse_scenario: JSON text
// -> StationScenario or problems). Checked: it never throws; a problem is never empty and an
// `invalid` one lists its issues; an accepted scenario writes back to a file that loads again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "server/scenario/scenario_loader.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const agv::Result<agv::StationScenario> r = agv::parse_scenario(text);
  if (!r.ok()) {
    if (r.problem().kind == agv::Problem::Kind::internal) std::abort();  // an escaped exception
    if (r.problem().issues.empty() && r.problem().detail.empty()) std::abort();
    return 0;
  }
  // What the station writes of a scenario it accepted, it must accept again.
  const std::string again = agv::scenario_to_json(r.value()).dump();
  if (!agv::parse_scenario(again).ok()) std::abort();
  return 0;
}
