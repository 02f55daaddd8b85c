// LiveClient: parsing and judging what a Foxglove client sends; the frames answered.
#include "server/foxglove/live_client.hpp"

#include "server/core/json_depth.hpp"

namespace agv::foxglove {

namespace {

using nlohmann::json;

/// Reads a non-negative integer that fits uint32 from j[key].
std::optional<std::uint32_t> u32_field(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number_integer()) return std::nullopt;
  if (it->is_number_unsigned()) {
    const auto v = it->get<std::uint64_t>();
    if (v > 0xFFFFFFFFu) return std::nullopt;
    return static_cast<std::uint32_t>(v);
  }
  const auto v = it->get<std::int64_t>();
  if (v < 0 || v > 0xFFFFFFFFll) return std::nullopt;
  return static_cast<std::uint32_t>(v);
}

/// At most this many error statuses answer one message; the rest are counted in one more.
constexpr std::size_t kMaxReplies = 8;
std::vector<std::string> capped(std::vector<std::string> errors) {
  if (errors.size() <= kMaxReplies) return errors;
  const std::size_t more = errors.size() - kMaxReplies;
  errors.resize(kMaxReplies);
  errors.push_back(status_json(2, "and " + std::to_string(more) + " more errors"));
  return errors;
}
}  // namespace

std::string status_json(int level, std::string_view message) {
  return json{{"op", "status"}, {"level", level}, {"message", message}}.dump();
}

std::string message_data_head(std::uint32_t subscription_id, std::uint64_t t_ns) {
  std::string h(13, '\0');
  h[0] = '\x01';
  for (std::size_t i = 0; i < 4; ++i)
    h[1 + i] = static_cast<char>((subscription_id >> (8 * i)) & 0xFFu);
  for (std::size_t i = 0; i < 8; ++i) h[5 + i] = static_cast<char>((t_ns >> (8 * i)) & 0xFFu);
  return h;
}

// --- one client ------------------------------------------------------------------------------

std::vector<std::string> LiveClient::handle_text(std::string_view text,
                                                 const ChannelExists& exists) {
  if (text.size() > kMaxClientMessageBytes) return {status_json(2, "message too long")};
  if (json_nesting_exceeds(text, kMaxClientJsonDepth))
    return {status_json(2, "message nested too deeply")};
  const json m = json::parse(text, nullptr, false);
  if (m.is_discarded() || !m.is_object()) return {status_json(2, "expected a JSON object")};
  const auto op = m.find("op");
  if (op == m.end() || !op->is_string()) return {status_json(2, "missing op")};
  const std::string& name = op->get_ref<const std::string&>();
  if (name == "subscribe") return capped(subscribe(m, exists));
  if (name == "unsubscribe") return capped(unsubscribe(m));
  return {status_json(2, "unsupported op " + json(name).dump())};
}

std::vector<std::string> LiveClient::handle_binary(std::string_view) {
  return {status_json(2, "binary client messages are not supported (no clientPublish)")};
}

std::vector<std::string> LiveClient::subscribe(const json& m, const ChannelExists& exists) {
  const auto list = m.find("subscriptions");
  if (list == m.end() || !list->is_array())
    return {status_json(2, "subscriptions must be an array")};
  std::vector<std::string> errors;
  for (const json& s : *list) {
    if (!s.is_object()) {
      errors.push_back(status_json(2, "a subscription must be an object"));
      continue;
    }
    const auto sub = u32_field(s, "id");
    const auto channel = u32_field(s, "channelId");
    if (!sub || !channel) {
      errors.push_back(status_json(2, "a subscription needs integer id and channelId"));
    } else if (!exists || !exists(*channel)) {
      errors.push_back(status_json(2, "no channel " + std::to_string(*channel)));
    } else if (by_subscription_.count(*sub) > 0) {
      errors.push_back(status_json(2, "subscription id " + std::to_string(*sub) + " in use"));
    } else if (by_channel_.count(*channel) > 0) {
      errors.push_back(
          status_json(2, "channel " + std::to_string(*channel) + " already subscribed"));
    } else {
      by_subscription_[*sub] = *channel;
      by_channel_[*channel] = *sub;
    }
  }
  return errors;
}

std::vector<std::string> LiveClient::unsubscribe(const json& m) {
  const auto list = m.find("subscriptionIds");
  if (list == m.end() || !list->is_array())
    return {status_json(2, "subscriptionIds must be an array")};
  std::vector<std::string> errors;
  for (const json& v : *list) {
    const json holder = {{"id", v}};
    const auto sub = u32_field(holder, "id");
    const auto it = sub ? by_subscription_.find(*sub) : by_subscription_.end();
    if (it == by_subscription_.end()) {
      errors.push_back(status_json(1, "no subscription " + v.dump()));
      continue;
    }
    by_channel_.erase(it->second);
    by_subscription_.erase(it);
  }
  return errors;
}

void LiveClient::forget_channels(const std::vector<std::uint32_t>& ids) {
  for (const std::uint32_t c : ids) {
    const auto it = by_channel_.find(c);
    if (it == by_channel_.end()) continue;
    by_subscription_.erase(it->second);
    by_channel_.erase(it);
  }
}

std::optional<std::uint32_t> LiveClient::subscription_of(std::uint32_t channel_id) const {
  const auto it = by_channel_.find(channel_id);
  if (it == by_channel_.end()) return std::nullopt;
  return it->second;
}

}  // namespace agv::foxglove
