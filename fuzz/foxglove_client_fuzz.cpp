// libFuzzer target: arbitrary bytes as the messages of one Foxglove WebSocket client (split at
// newlines, so that subscribe and unsubscribe build up state), each handled as text and as binary.
// No input may crash the server; every reply is one status object; a subscription always names
// a channel that exists; one message never gets more than nine replies.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/foxglove/live_client.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace fg = agv::foxglove;
  std::string_view rest(reinterpret_cast<const char*>(data), size);
  const fg::ChannelExists exists = [](std::uint32_t c) { return c < 64; };
  fg::LiveClient client;
  const auto check = [](const std::vector<std::string>& replies) {
    if (replies.size() > 9) std::abort();
    for (const std::string& r : replies) {
      const auto j = nlohmann::json::parse(r, nullptr, false);
      if (!j.is_object() || j.value("op", "") != "status") std::abort();
    }
  };
  while (!rest.empty()) {
    const std::size_t nl = rest.find('\n');
    const std::string_view message = rest.substr(0, nl);
    check(client.handle_text(message, exists));
    check(client.handle_binary(message));
    for (std::uint32_t c = 0; c < 70; ++c)
      if (client.subscription_of(c) && !exists(c)) std::abort();
    if (nl == std::string_view::npos) break;
    rest.remove_prefix(nl + 1);
  }
  return 0;
}
