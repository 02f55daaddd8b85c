#pragma once
// The VDA 5050 messages as JSON: parse (text → Result<message>, every mistake an Issue at its
// JSON Pointer, never an exception) and write (message → JSON, only the fields that are set).
// Parsing follows the 2.0 schemas; where a reading is chosen (the 1.1 key `instantActions`, the
// `actionName` of the 2.0.0 instantActions schema) it is named in docs/vda5050.md. Unknown
// fields are ignored, as the schemas allow them.
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/core/result.hpp"
#include "server/vda5050/messages.hpp"

namespace agv::vda5050 {

Result<Order> parse_order(std::string_view text);
Result<InstantActions> parse_instant_actions(std::string_view text);
Result<State> parse_state(std::string_view text);
Result<Connection> parse_connection(std::string_view text);
Result<Visualization> parse_visualization(std::string_view text);
Result<Factsheet> parse_factsheet(std::string_view text);

/// The same, from a parsed document.
Result<Order> order_from_json(const nlohmann::json& j);
Result<InstantActions> instant_actions_from_json(const nlohmann::json& j);
Result<State> state_from_json(const nlohmann::json& j);
Result<Connection> connection_from_json(const nlohmann::json& j);
Result<Visualization> visualization_from_json(const nlohmann::json& j);
Result<Factsheet> factsheet_from_json(const nlohmann::json& j);

nlohmann::json to_json(const Order& m);
nlohmann::json to_json(const InstantActions& m);
nlohmann::json to_json(const State& m);
nlohmann::json to_json(const Connection& m);
nlohmann::json to_json(const Visualization& m);
nlohmann::json to_json(const Factsheet& m);

/// The compact JSON text of a message, as published.
template <class Message>
std::string serialize(const Message& m) {
  return to_json(m).dump();
}

}  // namespace agv::vda5050
