#pragma once
// The live stream's client → server messages (JSON text frames), parsed without Beast so that the
// parser can be unit- and fuzz-tested alone, and the rule of which browser origins may open the
// stream. Server → client messages: ws_messages.hpp; both directions are documented in
// docs/server.md.
#include <string>
#include <string_view>
#include <vector>

namespace agv {

struct ClientMessage {
  enum class Type { subscribe, unsubscribe, auth, ping, cancel, invalid };
  Type type = Type::invalid;
  std::string topic;          ///< subscribe/unsubscribe: vehicles | events | vfh | grid | alarms
  std::string vehicle_id;     ///< vfh: whose histograms
  double max_rate_hz = 10.0;  ///< subscribe: clamped to [kMinRateHz, kMaxRateHz]
  std::string token;          ///< auth
  std::string run_id;  ///< cancel; subscribe grid: that active run's grid ("" = the newest run's)
  std::string error;   ///< invalid: what is wrong
};

inline constexpr double kMinRateHz = 0.1;
inline constexpr double kMaxRateHz = 50.0;
inline constexpr double kDefaultRateHz = 10.0;

/// Never throws; anything that is not a well-formed message becomes Type::invalid with a reason.
ClientMessage parse_client_message(std::string_view text);

/// Whether a WebSocket upgrade with this Origin header may open the stream: no Origin (not a
/// browser), the server's own host (http or https), or one of `allow_origins` ("*" = any).
bool stream_origin_allowed(std::string_view origin, std::string_view host,
                           const std::vector<std::string>& allow_origins);

}  // namespace agv
