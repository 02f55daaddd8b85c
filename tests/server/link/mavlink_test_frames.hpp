#pragma once
// Byte helpers and golden frames shared by the MAVLink codec tests: hex strings to bytes, the
// frames node-mavlink 2.3.0 produced for HEARTBEAT, COMMAND_ACK, COMMAND_LONG, LOCAL_POSITION_NED
// and SET_POSITION_TARGET_LOCAL_NED, and a CRC re-computation for edited frames. Test-only.
#include <cstdint>
#include <initializer_list>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "server/link/mavlink/mavlink.hpp"

namespace agv::mavlink_test {

using namespace agv::mavlink;
using Bytes = std::vector<std::uint8_t>;

inline Bytes hex(const std::string& s) {
  Bytes out;
  std::istringstream is(s);
  std::string tok;
  while (is >> tok) out.push_back(static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16)));
  return out;
}
inline Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// Golden frames produced by node-mavlink 2.3.0, verbatim.
inline const Bytes kHeartbeatV2 =
    hex("fd 09 00 00 00 ff be 00 00 00 00 00 00 00 06 08 00 00 03 5c 2b");
inline const Bytes kHeartbeatV1 = hex("fe 09 00 ff be 00 00 00 00 00 06 08 00 00 03 28 42");
inline const Bytes kCommandAck = hex("fd 02 00 00 07 01 01 4d 00 00 90 01 42 b1");
inline const Bytes kCommandLong =
    hex("fd 20 00 00 02 ff be 4c 00 00 00 00 80 3f 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 "
        "00 00 00 00 00 00 00 00 90 01 01 01 42 db");
inline const Bytes kLocalPosition =
    hex("fd 14 00 00 2a 01 01 20 00 00 40 e2 01 00 00 00 c0 3f 00 00 10 c0 00 00 00 00 00 00 00 3f "
        "59 21");
inline const Bytes kSetPositionTarget =
    hex("fd 35 00 00 01 ff be 54 00 00 e8 03 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 3f "
        "00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 00 cd cc 4c 3e e7 05 "
        "01 01 08 e4 38");

// Re-computes the CRC of a v2 frame in place (after editing its header), given CRC_EXTRA.
inline void fix_crc_v2(Bytes& f, std::uint8_t crc_extra) {
  const std::size_t len = f[1];
  std::uint16_t crc = crc16_mcrf4xx(std::span<const std::uint8_t>(f).subspan(1, 9 + len));
  crc = crc_accumulate(crc_extra, crc);
  f[10 + len] = static_cast<std::uint8_t>(crc & 0xFF);
  f[11 + len] = static_cast<std::uint8_t>(crc >> 8);
}

inline std::vector<Frame> parse(Parser& p, const Bytes& d) { return p.parse_datagram(d); }

}  // namespace agv::mavlink_test
