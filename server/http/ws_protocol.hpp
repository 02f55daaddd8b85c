#pragma once
// The live stream's client → server messages (JSON text frames), parsed without Beast so that the
// parser can be unit- and fuzz-tested alone. Server → client messages are built in
// server/http/http_server.cpp; both directions are documented in docs/server.md.
#include <string>
#include <string_view>

namespace agv {

struct ClientMessage {
  enum class Type { subscribe, unsubscribe, auth, ping, cancel, invalid };
  Type type = Type::invalid;
  std::string topic;          ///< subscribe/unsubscribe: vehicles | events | vfh | grid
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

}  // namespace agv
