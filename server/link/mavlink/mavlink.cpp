// The MAVLink frame codec: CRC, framing (v1 and v2 headers, v2 truncation) and the streaming
// parser with its counters. Messages and their layouts: mavlink_messages.cpp; signing:
// mavlink_signing.cpp; mission items and the global conversion: mavlink_mission.cpp.
#include "server/link/mavlink/mavlink.hpp"

#include <cstring>

#include "server/link/mavlink/mavlink_detail.hpp"

namespace agv::mavlink {

std::uint16_t crc16_mcrf4xx(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (const std::uint8_t b : bytes) crc = crc_accumulate(b, crc);
  return crc;
}

namespace detail {

std::uint16_t frame_crc(std::span<const std::uint8_t> frame, std::size_t end,
                        std::uint8_t crc_extra) {
  return crc_accumulate(crc_extra, crc16_mcrf4xx(frame.subspan(1, end - 1)));
}

}  // namespace detail

std::size_t encode(const Message& msg, std::uint8_t sysid, std::uint8_t compid, std::uint8_t seq,
                   std::span<std::uint8_t> out, Version version) {
  const std::uint32_t id = message_id(msg);
  const MessageInfo* info = find_message_info(id);
  if (info == nullptr) return 0;  // RawMessage of an id we cannot checksum
  if (version == Version::v1 && id > 0xFF) return 0;

  std::array<std::uint8_t, kMaxPayloadLen> payload{};
  std::size_t len = detail::write_payload(msg, payload);
  if (version == Version::v1) {
    len = info->min_len;  // v1: base fields only, never truncated
  } else {
    while (len > 1 && payload[len - 1] == 0) --len;  // v2 truncation, first byte kept
  }

  const std::size_t header = version == Version::v2 ? kHeaderLenV2 : kHeaderLenV1;
  const std::size_t total = header + len + kChecksumLen;
  if (out.size() < total) return 0;
  std::size_t i = 0;
  if (version == Version::v2) {
    out[i++] = kMagicV2;
    out[i++] = static_cast<std::uint8_t>(len);
    out[i++] = 0;  // incompat_flags: unsigned
    out[i++] = 0;  // compat_flags
    out[i++] = seq;
    out[i++] = sysid;
    out[i++] = compid;
    out[i++] = static_cast<std::uint8_t>(id);
    out[i++] = static_cast<std::uint8_t>(id >> 8);
    out[i++] = static_cast<std::uint8_t>(id >> 16);
  } else {
    out[i++] = kMagicV1;
    out[i++] = static_cast<std::uint8_t>(len);
    out[i++] = seq;
    out[i++] = sysid;
    out[i++] = compid;
    out[i++] = static_cast<std::uint8_t>(id);
  }
  std::memcpy(out.data() + i, payload.data(), len);
  i += len;
  const std::uint16_t crc = detail::frame_crc(out, i, info->crc_extra);
  out[i++] = static_cast<std::uint8_t>(crc & 0xFF);
  out[i++] = static_cast<std::uint8_t>(crc >> 8);
  return i;
}

std::vector<std::uint8_t> encode(const Message& msg, std::uint8_t sysid, std::uint8_t compid,
                                 std::uint8_t seq, Version version) {
  std::vector<std::uint8_t> out(kMaxFrameLen);
  out.resize(encode(msg, sysid, compid, seq, std::span<std::uint8_t>(out), version));
  return out;
}

namespace {

enum class HeaderCheck { ok, incomplete, bad_incompat_flags };

/// The header of the candidate frame at f[0] (a magic byte): its fields, its header length and
/// the frame's total length (signature included), checked to fit in `f`.
HeaderCheck read_header(std::span<const std::uint8_t> f, FrameHeader& h, std::size_t& header_len,
                        std::size_t& total) {
  const std::size_t avail = f.size();
  if (f[0] == kMagicV2) {
    if (avail < kHeaderLenV2 + kChecksumLen) return HeaderCheck::incomplete;
    h.version = Version::v2;
    h.len = f[1];
    h.incompat_flags = f[2];
    h.compat_flags = f[3];
    h.seq = f[4];
    h.sysid = f[5];
    h.compid = f[6];
    h.msgid = detail::v2_msgid(f);
    if ((h.incompat_flags & ~kIflagSigned) != 0) return HeaderCheck::bad_incompat_flags;
    header_len = kHeaderLenV2;
    total = header_len + h.len + kChecksumLen +
            ((h.incompat_flags & kIflagSigned) != 0 ? kSignatureLen : 0);
  } else {
    if (avail < kHeaderLenV1 + kChecksumLen) return HeaderCheck::incomplete;
    h.version = Version::v1;
    h.len = f[1];
    h.seq = f[2];
    h.sysid = f[3];
    h.compid = f[4];
    h.msgid = f[5];
    header_len = kHeaderLenV1;
    total = header_len + h.len + kChecksumLen;
  }
  return avail < total ? HeaderCheck::incomplete : HeaderCheck::ok;
}

/// The CRC follows the payload, LSB first.
bool crc_matches(std::span<const std::uint8_t> f, std::size_t header_len, std::size_t len,
                 std::uint8_t crc_extra) {
  const std::size_t at = header_len + len;
  const std::uint16_t crc = detail::frame_crc(f, at, crc_extra);
  return crc == static_cast<std::uint16_t>(f[at] | (f[at + 1] << 8));
}

}  // namespace

std::optional<Frame> Parser::next(std::span<const std::uint8_t> d, std::size_t& pos) {
  const std::size_t n = d.size();
  while (pos < n) {
    const std::uint8_t magic = d[pos];
    if (magic != kMagicV2 && magic != kMagicV1) {
      ++stats_.garbage_bytes;
      ++pos;
      continue;
    }
    const std::size_t start = pos;
    // A rejected candidate costs its magic byte as garbage; the scan resumes right after it, so
    // a real frame hidden behind a false magic is still found.
    const auto reject = [&](std::uint64_t& counter) {
      ++counter;
      ++stats_.garbage_bytes;
      pos = start + 1;
    };

    FrameHeader h;
    std::size_t header_len = 0;
    std::size_t total = 0;
    switch (read_header(d.subspan(start), h, header_len, total)) {
      case HeaderCheck::incomplete:
        reject(stats_.incomplete);
        continue;
      case HeaderCheck::bad_incompat_flags:
        reject(stats_.bad_incompat_flags);
        continue;
      case HeaderCheck::ok:
        break;
    }

    const MessageInfo* info = find_message_info(h.msgid);
    if (info == nullptr) {
      // Without CRC_EXTRA the frame cannot be verified. Skip its whole length:
      // vehicles stream many ids we do not know, and their payload bytes are not garbage.
      ++stats_.unknown_ids;
      pos = start + total;
      continue;
    }
    if (!crc_matches(d.subspan(start), header_len, h.len, info->crc_extra)) {
      reject(stats_.crc_errors);
      continue;
    }
    pos = start + total;  // a real frame (valid CRC) from here on: skipped whole if refused
    if (!signing_admits(d.subspan(start, total), h)) continue;
    if (h.version == Version::v1 && !config_.accept_v1) {
      ++stats_.v1_rejected;
      continue;
    }
    auto msg = decode_payload(h.msgid, d.subspan(start + header_len, h.len));
    ++stats_.frames_ok;
    if (h.version == Version::v1) ++stats_.v1_frames;
    if (h.len < info->len) ++stats_.truncated;
    if (h.len > info->len) ++stats_.extended;
    track_seq(h);
    return Frame{h, *msg};
  }
  return std::nullopt;
}

std::vector<Frame> Parser::parse_datagram(std::span<const std::uint8_t> datagram) {
  std::vector<Frame> frames;
  parse_datagram(datagram, [&](const Frame& f) { frames.push_back(f); });
  return frames;
}

void Parser::track_seq(const FrameHeader& h) {
  LinkSeq* link = nullptr;
  if (last_link_ < links_.size() && links_[last_link_].sysid == h.sysid &&
      links_[last_link_].compid == h.compid) {
    link = &links_[last_link_];
  } else {
    for (std::size_t i = 0; i < links_.size(); ++i) {
      if (links_[i].sysid == h.sysid && links_[i].compid == h.compid) {
        link = &links_[i];
        last_link_ = i;
        break;
      }
    }
  }
  if (link == nullptr) {
    links_.push_back({h.sysid, h.compid, h.seq, 1, 0});
    last_link_ = links_.size() - 1;
    return;
  }
  // As the C library's packet_rx_drop_count: the gap modulo 256 counts as lost, so a repeated
  // or reordered frame counts as a large loss (MAVLink has no reordering over one link).
  const auto gap = static_cast<std::uint8_t>(h.seq - link->last_seq - 1);
  link->lost += gap;
  stats_.lost += gap;
  link->last_seq = h.seq;
  ++link->frames;
}

}  // namespace agv::mavlink
