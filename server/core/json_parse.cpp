// parse_json: the depth bound first, then nlohmann's parser with its two failure kinds mapped.
#include "server/core/json_parse.hpp"

#include "server/core/json_depth.hpp"

namespace agv {

std::optional<nlohmann::json> parse_json(std::string_view text, JsonError& error,
                                         const nlohmann::json::parser_callback_t& callback,
                                         int max_depth) {
  if (json_nesting_exceeds(text, max_depth)) {
    error = {0, "nested deeper than " + std::to_string(max_depth) + " levels"};
    return std::nullopt;
  }
  try {
    return nlohmann::json::parse(text.begin(), text.end(), callback);
  } catch (const nlohmann::json::parse_error& e) {
    error = {e.byte, "parse error at byte " + std::to_string(e.byte)};
  } catch (const nlohmann::json::out_of_range& e) {
    // "number overflow parsing '1e999'": name the number and where it first stands.
    const std::string what = e.what();
    const std::size_t a = what.find('\'');
    const std::size_t b = a == std::string::npos ? a : what.find('\'', a + 1);
    const std::string number =
        b == std::string::npos ? std::string{} : what.substr(a + 1, b - a - 1);
    const std::size_t at = number.empty() ? std::string_view::npos : text.find(number);
    error = {at == std::string_view::npos ? 0 : at + 1,
             "number " + (number.empty() ? std::string("") : number + " ") +
                 "does not fit a double" +
                 (at == std::string_view::npos ? "" : " at byte " + std::to_string(at + 1))};
  }
  return std::nullopt;
}

}  // namespace agv
