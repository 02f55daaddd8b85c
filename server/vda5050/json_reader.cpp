// ObjectReader: the field accessors of a VDA 5050 message object, each adding an Issue at the
// field's JSON Pointer when the field is missing or wrong.
#include "server/vda5050/json_reader.hpp"

#include <cmath>
#include <limits>

#include "server/core/json_parse.hpp"

namespace agv::vda5050::detail {

namespace {

/// JSON numbers that hold an integral value (1 and 1.0 alike, as JSON Schema's "integer").
std::optional<double> integral_value(const nlohmann::json& v) {
  if (v.is_number_unsigned()) return static_cast<double>(v.get<std::uint64_t>());
  if (v.is_number_integer()) return static_cast<double>(v.get<std::int64_t>());
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (std::isfinite(d) && d == std::floor(d)) return d;
  }
  return std::nullopt;
}

std::string range_text(double min, double max) {
  auto text = [](double d) {
    nlohmann::json j = d;
    return j.dump();
  };
  if (min <= -ObjectReader::kNoBound) return "at most " + text(max);
  if (max >= ObjectReader::kNoBound) return "at least " + text(min);
  return "in [" + text(min) + ", " + text(max) + "]";
}

}  // namespace

ObjectReader::ObjectReader(const nlohmann::json& value, std::string pointer,
                           std::vector<Issue>& issues)
    : pointer_(std::move(pointer)), issues_(&issues) {
  if (value.is_object())
    object_ = &value;
  else
    issues.push_back({pointer_, "must be an object"});
}

std::string ObjectReader::pointer_of(std::string_view key) const {
  return pointer_ + "/" + std::string(key);
}

void ObjectReader::add(std::string_view key, std::string detail) const {
  issues_->push_back({pointer_of(key), std::move(detail)});
}

const nlohmann::json* ObjectReader::find(std::string_view key) const {
  if (object_ == nullptr) return nullptr;
  const auto it = object_->find(key);
  return it == object_->end() ? nullptr : &*it;
}

std::optional<std::string> ObjectReader::optional_string(std::string_view key) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_string()) {
    add(key, "must be a string");
    return std::nullopt;
  }
  return v->get<std::string>();
}

std::string ObjectReader::string(std::string_view key) const {
  if (is_object() && find(key) == nullptr) add(key, "is required");
  return optional_string(key).value_or(std::string{});
}

std::optional<bool> ObjectReader::optional_boolean(std::string_view key) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_boolean()) {
    add(key, "must be true or false");
    return std::nullopt;
  }
  return v->get<bool>();
}

bool ObjectReader::boolean(std::string_view key) const {
  if (is_object() && find(key) == nullptr) add(key, "is required");
  return optional_boolean(key).value_or(false);
}

std::optional<double> ObjectReader::optional_number(std::string_view key, double min,
                                                    double max) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) return std::nullopt;
  if (!v->is_number()) {
    add(key, "must be a number");
    return std::nullopt;
  }
  const double d = v->get<double>();
  if (!(d >= min && d <= max)) {
    add(key, "must be " + range_text(min, max));
    return std::nullopt;
  }
  return d;
}

double ObjectReader::number(std::string_view key, double min, double max) const {
  if (is_object() && find(key) == nullptr) add(key, "is required");
  return optional_number(key, min, max).value_or(0.0);
}

std::optional<std::int64_t> ObjectReader::optional_integer(std::string_view key, std::int64_t min,
                                                           std::int64_t max) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) return std::nullopt;
  const std::optional<double> d = v->is_number() ? integral_value(*v) : std::nullopt;
  if (!d) {
    add(key, "must be an integer");
    return std::nullopt;
  }
  if (!(*d >= static_cast<double>(min) && *d <= static_cast<double>(max))) {
    add(key, "must be " + range_text(static_cast<double>(min), static_cast<double>(max)));
    return std::nullopt;
  }
  return static_cast<std::int64_t>(*d);
}

std::int64_t ObjectReader::integer(std::string_view key, std::int64_t min, std::int64_t max) const {
  if (is_object() && find(key) == nullptr) add(key, "is required");
  return optional_integer(key, min, max).value_or(min);
}

std::uint32_t ObjectReader::uint32(std::string_view key) const {
  return static_cast<std::uint32_t>(integer(key, 0, std::numeric_limits<std::uint32_t>::max()));
}

const nlohmann::json* ObjectReader::array(std::string_view key, bool required) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (required && is_object()) add(key, "is required");
    return nullptr;
  }
  if (!v->is_array()) {
    add(key, "must be an array");
    return nullptr;
  }
  return v;
}

const nlohmann::json* ObjectReader::object(std::string_view key, bool required) const {
  const nlohmann::json* v = find(key);
  if (v == nullptr) {
    if (required && is_object()) add(key, "is required");
    return nullptr;
  }
  if (!v->is_object()) {
    add(key, "must be an object");
    return nullptr;
  }
  return v;
}

ObjectReader element(const nlohmann::json& array, std::size_t index,
                     const std::string& array_pointer, std::vector<Issue>& issues) {
  return ObjectReader(array[index], array_pointer + "/" + std::to_string(index), issues);
}

Header read_header(const ObjectReader& r) {
  Header h;
  h.headerId = r.uint32("headerId");
  h.timestamp = r.string("timestamp");
  h.version = r.string("version");
  h.manufacturer = r.string("manufacturer");
  h.serialNumber = r.string("serialNumber");
  return h;
}

Result<nlohmann::json> parse_document(std::string_view text) {
  if (text.size() > kMaxMessageBytes)
    return Problem::of(Problem::Kind::bad_request, "message of " + std::to_string(text.size()) +
                                                       " bytes exceeds " +
                                                       std::to_string(kMaxMessageBytes));
  JsonError error;
  std::optional<nlohmann::json> doc = parse_json(text, error);
  if (!doc) {
    Problem p = Problem::of(Problem::Kind::malformed, "not JSON: " + error.detail);
    p.position = error.byte;
    return p;
  }
  return std::move(*doc);
}

}  // namespace agv::vda5050::detail
