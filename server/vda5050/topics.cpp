// VDA 5050 topics (build, check, read back), ISO 8601 timestamps and the per-topic headerId.
#include "server/vda5050/topics.hpp"

#include <chrono>
#include <cstdio>
#include <vector>

#include "server/core/clock.hpp"

namespace agv::vda5050 {

namespace {

bool serial_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '.' || c == ':' || c == '-';
}

std::vector<std::string_view> split(std::string_view text, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= text.size(); ++i) {
    if (i == text.size() || text[i] == sep) {
      out.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  }
  return out;
}

}  // namespace

std::optional<std::string> topic_element_problem(std::string_view element, bool serial) {
  if (element.empty()) return "must not be empty";
  for (const char c : element) {
    if (c == '/' || c == '+' || c == '#' || c == '$' || c == '\0')
      return "must not contain '/', '+', '#', '$' or NUL (MQTT reserves them)";
    if (serial && !serial_char(c)) return "may hold only A-Z a-z 0-9 _ . : -";
  }
  return std::nullopt;
}

Status check_address(const VehicleAddress& a) {
  std::vector<Issue> issues;
  if (auto p = topic_element_problem(a.interfaceName, false))
    issues.push_back({"/interfaceName", *p});
  if (auto p = topic_element_problem(a.manufacturer, false))
    issues.push_back({"/manufacturer", *p});
  if (auto p = topic_element_problem(a.serialNumber, true)) issues.push_back({"/serialNumber", *p});
  if (issues.empty()) return Ok{};
  return Problem::of(Problem::Kind::invalid, "not a VDA 5050 topic address", std::move(issues));
}

std::string topic_of(const VehicleAddress& a, Topic t) {
  return a.interfaceName + "/" + std::string(kMajorVersion) + "/" + a.manufacturer + "/" +
         a.serialNumber + "/" + std::string(name_of(t));
}

std::string wildcard_of(std::string_view interfaceName, Topic t) {
  return std::string(interfaceName) + "/" + std::string(kMajorVersion) + "/+/+/" +
         std::string(name_of(t));
}

std::optional<ParsedTopic> parse_topic(std::string_view topic) {
  const std::vector<std::string_view> levels = split(topic, '/');
  if (levels.size() != 5 || levels[1] != kMajorVersion) return std::nullopt;
  ParsedTopic out;
  out.address = {std::string(levels[0]), std::string(levels[2]), std::string(levels[3])};
  if (!check_address(out.address)) return std::nullopt;
  const auto table = names<Topic>();
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (table[i] == levels[4]) {
      out.topic = static_cast<Topic>(i);
      return out;
    }
  }
  return std::nullopt;
}

std::string iso8601_utc(std::int64_t unix_ms) {
  using namespace std::chrono;
  const sys_time<milliseconds> t{milliseconds{unix_ms}};
  const sys_days day = floor<days>(t);
  const year_month_day ymd{day};
  const hh_mm_ss<milliseconds> hms{t - day};
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04d-%02u-%02uT%02d:%02d:%02d.%03dZ",
                static_cast<int>(ymd.year()), static_cast<unsigned>(ymd.month()),
                static_cast<unsigned>(ymd.day()), static_cast<int>(hms.hours().count()),
                static_cast<int>(hms.minutes().count()), static_cast<int>(hms.seconds().count()),
                static_cast<int>(hms.subseconds().count()));
  return buf;
}

Header HeaderCounter::next(Topic t) {
  Header h;
  h.headerId = counters_[static_cast<std::size_t>(t)].fetch_add(1, std::memory_order_relaxed);
  h.timestamp = iso8601_utc(wall_ms());
  h.version = std::string(kProtocolVersion);
  h.manufacturer = manufacturer_;
  h.serialNumber = serial_;
  return h;
}

}  // namespace agv::vda5050
