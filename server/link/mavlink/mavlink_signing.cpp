// MAVLink 2 signing: SHA-256, keys from passphrases, signing frames, and the parser's check of
// signatures and of the timestamp replay rule.
#include <vector>

#include "server/link/mavlink/mavlink.hpp"
#include "server/link/mavlink/mavlink_detail.hpp"

namespace agv::mavlink {

namespace {
constexpr std::array<std::uint32_t, 64> kSha256K = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

constexpr std::uint32_t rotr(std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

void sha256_block(std::array<std::uint32_t, 8>& h, const std::uint8_t* p) {
  std::array<std::uint32_t, 64> w{};
  for (std::size_t i = 0; i < 16; ++i)
    w[i] = (static_cast<std::uint32_t>(p[4 * i]) << 24) |
           (static_cast<std::uint32_t>(p[4 * i + 1]) << 16) |
           (static_cast<std::uint32_t>(p[4 * i + 2]) << 8) |
           static_cast<std::uint32_t>(p[4 * i + 3]);
  for (std::size_t i = 16; i < 64; ++i) {
    const std::uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
    const std::uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
    w[i] = w[i - 16] + s0 + w[i - 7] + s1;
  }
  std::uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], k = h[7];
  for (std::size_t i = 0; i < 64; ++i) {
    const std::uint32_t t1 =
        k + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) + kSha256K[i] + w[i];
    const std::uint32_t t2 =
        (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & c) ^ (b & c));
    k = g;
    g = f;
    f = e;
    e = d + t1;
    d = c;
    c = b;
    b = a;
    a = t1 + t2;
  }
  h[0] += a;
  h[1] += b;
  h[2] += c;
  h[3] += d;
  h[4] += e;
  h[5] += f;
  h[6] += g;
  h[7] += k;
}
}  // namespace

std::array<std::uint8_t, 32> sha256(std::span<const std::uint8_t> bytes) {
  std::array<std::uint32_t, 8> h = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::size_t i = 0;
  for (; i + 64 <= bytes.size(); i += 64) sha256_block(h, bytes.data() + i);
  // Padding: 0x80, zeros, the bit length big-endian in the last 8 bytes (one or two blocks).
  std::array<std::uint8_t, 128> tail{};
  const std::size_t rest = bytes.size() - i;
  for (std::size_t j = 0; j < rest; ++j) tail[j] = bytes[i + j];
  tail[rest] = 0x80;
  const std::size_t blocks = rest + 1 + 8 <= 64 ? 1 : 2;
  const std::uint64_t bits = static_cast<std::uint64_t>(bytes.size()) * 8;
  for (std::size_t j = 0; j < 8; ++j)
    tail[blocks * 64 - 1 - j] = static_cast<std::uint8_t>(bits >> (8 * j));
  for (std::size_t b = 0; b < blocks; ++b) sha256_block(h, tail.data() + 64 * b);
  std::array<std::uint8_t, 32> out{};
  for (std::size_t j = 0; j < 8; ++j)
    for (std::size_t k = 0; k < 4; ++k)
      out[4 * j + k] = static_cast<std::uint8_t>(h[j] >> (24 - 8 * k));
  return out;
}

SigningKey signing_key_from_passphrase(std::string_view passphrase) {
  std::vector<std::uint8_t> b(passphrase.begin(), passphrase.end());
  return sha256(b);
}

namespace {
/// First 48 bits of SHA-256(key ‖ frame[0, n − 6)), the signed part.
std::array<std::uint8_t, 6> signature_of(std::span<const std::uint8_t> frame_without_sig,
                                         const SigningKey& key) {
  std::vector<std::uint8_t> buf(key.begin(), key.end());
  buf.insert(buf.end(), frame_without_sig.begin(), frame_without_sig.end());
  const auto digest = sha256(buf);
  std::array<std::uint8_t, 6> sig{};
  for (std::size_t i = 0; i < 6; ++i) sig[i] = digest[i];
  return sig;
}
}  // namespace

bool sign_frame(std::vector<std::uint8_t>& f, const SigningKey& key, std::uint8_t link_id,
                std::uint64_t timestamp) {
  if (f.size() < kHeaderLenV2 + kChecksumLen || f[0] != kMagicV2 ||
      f.size() != kHeaderLenV2 + f[1] + kChecksumLen)
    return false;
  const MessageInfo* info = find_message_info(detail::v2_msgid(f));
  if (info == nullptr) return false;
  f[2] = static_cast<std::uint8_t>(f[2] | kIflagSigned);
  const std::size_t crc_at = kHeaderLenV2 + f[1];
  const std::uint16_t crc = detail::frame_crc(f, crc_at, info->crc_extra);
  f[crc_at] = static_cast<std::uint8_t>(crc & 0xFF);
  f[crc_at + 1] = static_cast<std::uint8_t>(crc >> 8);
  f.push_back(link_id);
  for (std::size_t i = 0; i < 6; ++i) f.push_back(static_cast<std::uint8_t>(timestamp >> (8 * i)));
  const auto sig = signature_of(f, key);
  f.insert(f.end(), sig.begin(), sig.end());
  return true;
}

bool Parser::signing_admits(std::span<const std::uint8_t> frame, const FrameHeader& h) {
  if ((h.incompat_flags & kIflagSigned) != 0) {
    if (!config_.signing_key) {  // no key configured: a signed frame is skipped, never trusted
      ++stats_.signed_skipped;
      return false;
    }
    if (!verify_signature(frame, h)) return false;  // a wrong or replayed signature
    ++stats_.signed_ok;
    return true;
  }
  if (config_.signing_key && !config_.accept_unsigned) {
    ++stats_.unsigned_rejected;  // v1 frames are never signed: rejected too
    return false;
  }
  return true;
}

bool Parser::verify_signature(std::span<const std::uint8_t> frame, const FrameHeader& h) {
  const std::span<const std::uint8_t> signed_part = frame.first(frame.size() - 6);
  const auto want = signature_of(signed_part, *config_.signing_key);
  // Constant-time compare: a forger learns nothing from the timing.
  std::uint8_t diff = 0;
  for (std::size_t i = 0; i < 6; ++i)
    diff = static_cast<std::uint8_t>(diff | (want[i] ^ frame[frame.size() - 6 + i]));
  if (diff != 0) {
    ++stats_.bad_signatures;
    return false;
  }
  const std::size_t at = frame.size() - kSignatureLen;
  const std::uint8_t link_id = frame[at];
  std::uint64_t ts = 0;
  for (std::size_t i = 0; i < 6; ++i)
    ts |= static_cast<std::uint64_t>(frame[at + 1 + i]) << (8 * i);
  // Replay rule of MAVLink 2 signing: per (sysid, compid, link_id) stream the timestamp must
  // grow. A new stream is accepted at any timestamp (we keep no wall-clock signing time).
  for (auto& s : sign_streams_) {
    if (s.sysid == h.sysid && s.compid == h.compid && s.link_id == link_id) {
      if (ts <= s.timestamp) {
        ++stats_.replayed;
        return false;
      }
      s.timestamp = ts;
      return true;
    }
  }
  if (sign_streams_.size() < 256) sign_streams_.push_back({h.sysid, h.compid, link_id, ts});
  return true;
}

}  // namespace agv::mavlink
