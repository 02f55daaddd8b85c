// libFuzzer target: arbitrary bytes into the site map parser (sim/site_map.hpp, parse_site_map:
// a ROS map_server YAML and its image). The input is split at the first NUL: the YAML before it,
// the image bytes (PGM, PNG, BMP) after it. Checked: it never throws; a map it returns has the
// size its cells say, and a refusal names what is wrong.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string_view>

#include "sim/site_map.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  const std::size_t nul = all.find('\0');
  const std::string_view yaml = all.substr(0, nul);
  const std::span<const std::uint8_t> image =
      nul == std::string_view::npos ? std::span<const std::uint8_t>{}
                                    : std::span<const std::uint8_t>(data + nul + 1, size - nul - 1);
  const auto r = agv::parse_site_map(yaml, image);
  if (!r.ok()) {
    if (r.error().message.empty()) std::abort();
    return 0;
  }
  const agv::SiteMap& m = r.value();
  if (m.width <= 0 || m.height <= 0 ||
      m.cells.size() != static_cast<std::size_t>(m.width) * static_cast<std::size_t>(m.height))
    std::abort();
  return 0;
}
