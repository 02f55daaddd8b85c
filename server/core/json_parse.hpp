#pragma once
// The one way the server parses a JSON document it did not write (REST bodies, scenario files,
// WebSocket messages): nesting bounded (kMaxJsonDepth, checked in one pass before parsing), and
// every failure, a number that does not fit a double included, reported with the byte where it
// is instead of escaping as an exception.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace agv {

/// The deepest nesting of arrays and objects accepted (docs/server.md). Scenario files need 6.
inline constexpr int kMaxJsonDepth = 64;

struct JsonError {
  std::size_t byte = 0;  ///< 1-based offset of the failure in the text (0: not known)
  std::string detail;    ///< a sentence, e.g. "parse error at byte 12: ..."
};

/// The document, or nullopt with `error` set. `callback` as nlohmann's parser callback.
std::optional<nlohmann::json> parse_json(
    std::string_view text, JsonError& error,
    const nlohmann::json::parser_callback_t& callback = nullptr, int max_depth = kMaxJsonDepth);

}  // namespace agv
