#pragma once
// The one spelling of each enumeration's values: a table of {value, name} next to the enum,
// which its to_string, its parse function and the scenario file format all read.
#include <cstddef>
#include <optional>
#include <string_view>

namespace agv {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

/// The name of v in `table`, or `fallback` when v is not in it.
template <class E, std::size_t N>
constexpr const char* enum_name(const EnumName<E> (&table)[N], E v, const char* fallback = "?") {
  for (const auto& e : table)
    if (e.value == v) return e.name;
  return fallback;
}

/// The value named `text` in `table`; nullopt when no value has that name.
template <class E, std::size_t N>
constexpr std::optional<E> enum_parse(const EnumName<E> (&table)[N], std::string_view text) {
  for (const auto& e : table)
    if (text == e.name) return e.value;
  return std::nullopt;
}

}  // namespace agv
