#pragma once
// What the MAVLink codec's source files share and callers do not see: the frame CRC, the v2
// message id bytes and payload encoding (mavlink.cpp, mavlink_messages.cpp, mavlink_signing.cpp).
#include <cstddef>
#include <cstdint>
#include <span>

#include "server/link/mavlink/mavlink.hpp"

namespace agv::mavlink::detail {

/// The checksum of a frame whose header and payload end at `end` (where the CRC goes): CRC-16
/// over everything after the magic byte, then CRC_EXTRA.
std::uint16_t frame_crc(std::span<const std::uint8_t> frame, std::size_t end,
                        std::uint8_t crc_extra);

/// The 24-bit message id of a v2 header (bytes 7..9, LSB first).
inline std::uint32_t v2_msgid(std::span<const std::uint8_t> f) {
  return static_cast<std::uint32_t>(f[7]) | (static_cast<std::uint32_t>(f[8]) << 8) |
         (static_cast<std::uint32_t>(f[9]) << 16);
}

/// Writes msg's payload (untruncated: every field, extensions included) and returns its length.
std::size_t write_payload(const Message& msg, std::span<std::uint8_t, kMaxPayloadLen> payload);

}  // namespace agv::mavlink::detail
