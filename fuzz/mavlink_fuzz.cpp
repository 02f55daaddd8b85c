// libFuzzer target: arbitrary bytes as one datagram into the MAVLink parser (no input
// may crash the server). Also checks the accounting invariant and that every accepted frame
// re-encodes and re-parses to the same message id; then once more with a signing key.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "server/link/mavlink/mavlink.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace mav = agv::mavlink;
  mav::Parser parser;
  std::size_t accepted_bytes = 0;
  parser.parse_datagram(std::span<const std::uint8_t>(data, size), [&](const mav::Frame& f) {
    accepted_bytes +=
        f.header.len + mav::kChecksumLen +
        (f.header.version == mav::Version::v2 ? mav::kHeaderLenV2 : mav::kHeaderLenV1);
    const auto again = mav::encode(f.message, f.header.sysid, f.header.compid, f.header.seq);
    if (again.empty()) std::abort();  // every accepted id is one we can encode
    mav::Parser p2;
    const auto frames = p2.parse_datagram(again);
    if (frames.size() != 1 || frames[0].header.msgid != f.header.msgid) std::abort();
  });
  if (accepted_bytes + parser.stats().garbage_bytes > size) std::abort();

  // The same bytes on a signed link: the signature / replay / unsigned-rejection paths. Every
  // accepted frame re-signed with the key must verify on a fresh keyed parser.
  static const mav::SigningKey key = mav::signing_key_from_passphrase("fuzz");
  mav::ParserConfig keyed;
  keyed.signing_key = key;
  mav::Parser signed_parser(keyed);
  std::size_t signed_bytes = 0;
  signed_parser.parse_datagram(std::span<const std::uint8_t>(data, size), [&](const mav::Frame& f) {
    signed_bytes += mav::kHeaderLenV2 + f.header.len + mav::kChecksumLen + mav::kSignatureLen;
    auto again = mav::encode(f.message, f.header.sysid, f.header.compid, f.header.seq);
    if (!mav::sign_frame(again, key, 0, 1)) std::abort();
    mav::Parser p2(keyed);
    if (p2.parse_datagram(again).size() != 1) std::abort();
  });
  if (signed_bytes + signed_parser.stats().garbage_bytes > size) std::abort();
  return 0;
}
