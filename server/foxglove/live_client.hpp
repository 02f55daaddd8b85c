#pragma once
// One Foxglove WebSocket client's side of the protocol (foxglove.websocket.v1): what it may
// send (subscribe, unsubscribe), its subscriptions, and the frames the server answers with.
// Pure and small on purpose: it is the parser of untrusted input, fuzzed on its own
// (fuzz/foxglove_client_fuzz.cpp).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace agv::foxglove {

/// level: 0 info, 1 warning, 2 error.
std::string status_json(int level, std::string_view message);
/// The 13-byte head of a binary messageData frame (opcode 0x01, subscription id, receive time in
/// ns), little endian; the payload follows it.
std::string message_data_head(std::uint32_t subscription_id, std::uint64_t t_ns);

/// Whether the server offers a channel id now.
using ChannelExists = std::function<bool(std::uint32_t channel_id)>;

/// One client: its subscriptions, and the replies to what it sends. Never throws on any input:
/// malformed or unknown messages are answered with an error status and change nothing.
class LiveClient {
 public:
  /// Handles one text message; returns the status messages to send back (none when all is well).
  std::vector<std::string> handle_text(std::string_view text, const ChannelExists& exists);
  /// Binary client messages (client publish, service calls) are not offered.
  std::vector<std::string> handle_binary(std::string_view bytes);
  /// Channels that went away lose their subscriptions.
  void forget_channels(const std::vector<std::uint32_t>& ids);
  /// The client's subscription id for the channel, if it subscribed.
  std::optional<std::uint32_t> subscription_of(std::uint32_t channel_id) const;
  std::size_t subscriptions() const { return by_subscription_.size(); }

 private:
  std::vector<std::string> subscribe(const nlohmann::json& m, const ChannelExists& exists);
  std::vector<std::string> unsubscribe(const nlohmann::json& m);
  std::map<std::uint32_t, std::uint32_t> by_subscription_;  ///< subscription id → channel
  std::map<std::uint32_t, std::uint32_t> by_channel_;       ///< channel → subscription id
};

/// The largest client text message handled; longer ones are refused unread.
inline constexpr std::size_t kMaxClientMessageBytes = 64 * 1024;
/// The deepest JSON nesting accepted in a client message (subscribe needs 3).
inline constexpr int kMaxClientJsonDepth = 8;

}  // namespace agv::foxglove
