// libFuzzer target: arbitrary bytes as one text frame of a live-stream client into
// parse_client_message (server/http/ws_protocol.cpp), the parser the WebSocket sessions use.
// Checked: it never throws; a message is either of a type or invalid with a reason, and a
// subscription's rate stays within its clamp.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "server/http/ws_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const agv::ClientMessage m = agv::parse_client_message(text);
  using Type = agv::ClientMessage::Type;
  if ((m.type == Type::invalid) == m.error.empty()) std::abort();
  if (m.type == Type::subscribe &&
      !(m.max_rate_hz >= agv::kMinRateHz && m.max_rate_hz <= agv::kMaxRateHz))
    std::abort();
  agv::stream_origin_allowed(text, "127.0.0.1:8080", {"http://example.com"});
  return 0;
}
