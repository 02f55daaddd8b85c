// The live stream's client → server messages and the origin rule (see ws_protocol.hpp).
#include "server/http/ws_protocol.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "server/core/json_parse.hpp"

namespace agv {

ClientMessage parse_client_message(std::string_view text) {
  ClientMessage m;
  JsonError error;
  std::optional<nlohmann::json> parsed = parse_json(text, error);
  if (!parsed) {
    m.error = "not valid JSON (" + error.detail + ")";
    return m;
  }
  const nlohmann::json& j = *parsed;
  if (!j.is_object()) {
    m.error = "a message must be a JSON object with a \"type\"";
    return m;
  }
  auto str = [&](const char* key, std::string& out, bool required) {
    auto it = j.find(key);
    if (it == j.end()) {
      if (required) m.error = std::string("missing \"") + key + "\"";
      return !required;
    }
    if (!it->is_string()) {
      m.error = std::string("\"") + key + "\" must be a string";
      return false;
    }
    out = it->get<std::string>();
    return true;
  };
  std::string type;
  if (!str("type", type, true)) return m;
  if (type == "subscribe" || type == "unsubscribe") {
    if (!str("topic", m.topic, true)) return m;
    if (m.topic != "vehicles" && m.topic != "events" && m.topic != "vfh" && m.topic != "grid" &&
        m.topic != "alarms") {
      m.error = "unknown topic \"" + m.topic + "\" (vehicles, events, vfh, grid, alarms)";
      return m;
    }
    if (!str("vehicle_id", m.vehicle_id, type == "subscribe" && m.topic == "vfh")) return m;
    if (!str("run_id", m.run_id, false)) return m;
    if (!m.run_id.empty() && m.topic != "grid") {
      m.error = "\"run_id\" is only for the grid topic (an active run's live grid)";
      return m;
    }
    if (auto it = j.find("max_rate_hz"); it != j.end()) {
      if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() <= 0.0) {
        m.error = "\"max_rate_hz\" must be a number > 0";
        return m;
      }
      m.max_rate_hz = std::clamp(it->get<double>(), kMinRateHz, kMaxRateHz);
    } else {
      m.max_rate_hz = kDefaultRateHz;
    }
    m.type =
        type == "subscribe" ? ClientMessage::Type::subscribe : ClientMessage::Type::unsubscribe;
  } else if (type == "auth") {
    if (!str("token", m.token, true)) return m;
    m.type = ClientMessage::Type::auth;
  } else if (type == "ping") {
    m.type = ClientMessage::Type::ping;
  } else if (type == "cancel") {
    if (!str("run_id", m.run_id, true)) return m;
    m.type = ClientMessage::Type::cancel;
  } else {
    m.error = "unknown message type \"" + type + "\" (subscribe, unsubscribe, auth, ping, cancel)";
  }
  return m;
}

bool stream_origin_allowed(std::string_view origin, std::string_view host,
                           const std::vector<std::string>& allow_origins) {
  if (origin.empty()) return true;  // not a browser
  const std::string o(origin);
  if (o == "http://" + std::string(host) || o == "https://" + std::string(host)) return true;
  for (const auto& a : allow_origins)
    if (a == "*" || a == o) return true;
  return false;
}

}  // namespace agv
