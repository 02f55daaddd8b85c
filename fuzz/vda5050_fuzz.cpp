// libFuzzer target: arbitrary bytes as the payload of every VDA 5050 topic (no input may crash
// the server). Each parser returns a message or a Problem, never throws; a parsed message written
// back (serialize) parses again to the same message.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "server/vda5050/message_json.hpp"

namespace {

template <class Message, class Parse>
void check(std::string_view text, Parse parse) {
  const agv::Result<Message> m = parse(text);
  if (!m.ok()) {
    if (m.problem().kind == agv::Problem::Kind::invalid && m.problem().issues.empty())
      std::abort();  // an invalid message names what is wrong
    return;
  }
  const agv::Result<Message> again = parse(agv::vda5050::serialize(*m));
  if (!again.ok() || !(*again == *m)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace v = agv::vda5050;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  check<v::Order>(text, v::parse_order);
  check<v::InstantActions>(text, v::parse_instant_actions);
  check<v::State>(text, v::parse_state);
  check<v::Connection>(text, v::parse_connection);
  check<v::Visualization>(text, v::parse_visualization);
  check<v::Factsheet>(text, v::parse_factsheet);
  return 0;
}
