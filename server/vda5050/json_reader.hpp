#pragma once
// Reading one JSON object of a VDA 5050 message field by field: each accessor returns the value
// (or a default) and, when the field is missing or of the wrong type or range, adds an Issue at
// the field's JSON Pointer, so one pass reports every mistake of a message. Internal to the
// vda5050 part (message_read*.cpp).
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/core/result.hpp"
#include "server/vda5050/messages.hpp"

namespace agv::vda5050::detail {

class ObjectReader {
 public:
  /// Reads `value` found at `pointer`; an Issue there when it is not an object.
  ObjectReader(const nlohmann::json& value, std::string pointer, std::vector<Issue>& issues);

  bool is_object() const { return object_ != nullptr; }
  const std::string& pointer() const { return pointer_; }
  std::string pointer_of(std::string_view key) const;
  std::vector<Issue>& issues() const { return *issues_; }
  /// The field, or nullptr when absent (or when this is not an object).
  const nlohmann::json* find(std::string_view key) const;

  std::string string(std::string_view key) const;
  std::optional<std::string> optional_string(std::string_view key) const;
  bool boolean(std::string_view key) const;
  std::optional<bool> optional_boolean(std::string_view key) const;
  double number(std::string_view key, double min = -kNoBound, double max = kNoBound) const;
  std::optional<double> optional_number(std::string_view key, double min = -kNoBound,
                                        double max = kNoBound) const;
  /// An integer in [min, max]; a number with a fraction is wrong.
  std::optional<std::int64_t> optional_integer(std::string_view key, std::int64_t min,
                                               std::int64_t max) const;
  std::int64_t integer(std::string_view key, std::int64_t min, std::int64_t max) const;
  /// A uint32 of the protocol (headerId, sequenceId, orderUpdateId).
  std::uint32_t uint32(std::string_view key) const;
  /// The array, or nullptr (an Issue when required or not an array).
  const nlohmann::json* array(std::string_view key, bool required) const;
  /// The object, or nullptr (an Issue when required or not an object).
  const nlohmann::json* object(std::string_view key, bool required) const;

  /// An enum spelled as in names<E>().
  template <class E>
  std::optional<E> optional_enumeration(std::string_view key) const {
    const nlohmann::json* v = find(key);
    if (v == nullptr) return std::nullopt;
    if (v->is_string()) {
      const auto table = names<E>();
      const auto& text = v->get_ref<const std::string&>();
      for (std::size_t i = 0; i < table.size(); ++i)
        if (table[i] == text) return static_cast<E>(i);
    }
    add(key, "must be one of " + join(names<E>()));
    return std::nullopt;
  }
  template <class E>
  E enumeration(std::string_view key) const {
    if (find(key) == nullptr) {
      if (is_object()) add(key, "is required");
      return E{};
    }
    return optional_enumeration<E>(key).value_or(E{});
  }

  void add(std::string_view key, std::string detail) const;

  static constexpr double kNoBound = std::numeric_limits<double>::infinity();

 private:
  template <std::size_t N>
  static std::string join(const std::array<std::string_view, N>& table) {
    std::string out;
    for (std::size_t i = 0; i < N; ++i) out += (i ? ", " : "") + std::string(table[i]);
    return out;
  }

  const nlohmann::json* object_ = nullptr;
  std::string pointer_;
  std::vector<Issue>* issues_;
};

/// The reader of element `index` of `array` (found at `array_pointer`).
ObjectReader element(const nlohmann::json& array, std::size_t index,
                     const std::string& array_pointer, std::vector<Issue>& issues);

/// The header fields, every one required.
Header read_header(const ObjectReader& r);

/// A parsed document, or the Problem of text that is not JSON (or too large, too deep).
Result<nlohmann::json> parse_document(std::string_view text);

/// The message when `issues` is empty, else the Problem naming every issue.
template <class Message>
Result<Message> finish(Message m, std::vector<Issue> issues, std::string_view what) {
  if (issues.empty()) return m;
  return Problem::of(Problem::Kind::invalid,
                     "not a valid VDA 5050 " + std::string(what) + " message", std::move(issues));
}

}  // namespace agv::vda5050::detail
