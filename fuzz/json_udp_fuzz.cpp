// libFuzzer target: arbitrary bytes as one datagram into the JSON-over-UDP parser (no
// input may crash the server). Also checks that every accepted packet re-encodes (unless the
// re-encoding outgrows the datagram limit) and re-parses to the same type and envelope.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "server/link/json/json_udp.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace ju = agv::json_udp;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const ju::ParseResult r = ju::parse(text);
  if (r.ok() == !r.error.empty()) std::abort();  // exactly one of packet / error
  if (!r.ok()) return 0;
  if (size > ju::kMaxDatagram) std::abort();
  std::string err;
  const std::string again = ju::encode(r.packet->envelope, r.packet->payload, &err);
  if (again.empty()) {
    // Re-encoding may grow a packet ("1e5" → "100000.0", a default z written out); nothing else
    // may make a parsed packet unencodable.
    if (err.find("exceeds") == std::string::npos) std::abort();
    return 0;
  }
  const ju::ParseResult r2 = ju::parse(again);
  if (!r2.ok() || r2.packet->payload.index() != r.packet->payload.index() ||
      !(r2.packet->envelope == r.packet->envelope))
    std::abort();
  return 0;
}
