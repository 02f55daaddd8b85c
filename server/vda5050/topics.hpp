#pragma once
// VDA 5050's MQTT topics and headers: the topic of a vehicle's message,
// `{interface}/{majorVersion}/{manufacturer}/{serialNumber}/{topic}` (interface `uagv`, major
// version `v2`), its reading back, the QoS and retain flag of each topic, and the header of
// each outgoing message (headerId counting per topic, the ISO 8601 timestamp).
#include <array>
#include <atomic>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "server/core/result.hpp"
#include "server/vda5050/messages.hpp"

namespace agv::vda5050 {

inline constexpr std::string_view kDefaultInterface = "uagv";
inline constexpr std::string_view kMajorVersion = "v2";

/// The subtopics of 2.0, in the order of names<Topic>().
enum class Topic { order, instantActions, state, visualization, connection, factsheet };
inline constexpr std::size_t kTopicCount = 6;

template <>
constexpr auto names<Topic>() {
  return std::array<std::string_view, kTopicCount>{"order",         "instantActions", "state",
                                                   "visualization", "connection",     "factsheet"};
}

/// QoS 0 for every topic but `connection`, which is QoS 1 (and retained, as the vehicle's last
/// will is); the other topics are not retained.
constexpr int qos_of(Topic t) { return t == Topic::connection ? 1 : 0; }
constexpr bool retained(Topic t) { return t == Topic::connection; }

/// Who a topic belongs to: the interface name and the vehicle.
struct VehicleAddress {
  std::string interfaceName = std::string(kDefaultInterface);
  std::string manufacturer;
  std::string serialNumber;
  friend bool operator==(const VehicleAddress&, const VehicleAddress&) = default;
};

/// Why `element` cannot be a topic level (empty, or holding `/`, `+`, `#` or `$`, which MQTT
/// reserves), or nullopt when it can. `serial` also allows only A-Z a-z 0-9 _ . : - as the
/// serialNumber of 2.0 does.
std::optional<std::string> topic_element_problem(std::string_view element, bool serial);

/// Every element of the address checked; the issues point at /interfaceName, /manufacturer,
/// /serialNumber.
Status check_address(const VehicleAddress& a);

/// `uagv/v2/KIT/0001/order`.
std::string topic_of(const VehicleAddress& a, Topic t);
/// The subscription of every vehicle's `t` under an interface: `uagv/v2/+/+/state`.
std::string wildcard_of(std::string_view interfaceName, Topic t);

struct ParsedTopic {
  VehicleAddress address;
  Topic topic = Topic::state;
};
/// The address and subtopic of a topic string, or nullopt when it is not a VDA 5050 2.x topic.
std::optional<ParsedTopic> parse_topic(std::string_view topic);

/// ISO 8601 UTC with milliseconds, "2017-04-15T11:40:03.120Z", of Unix milliseconds.
std::string iso8601_utc(std::int64_t unix_ms);

/// The headers of one sender's messages: headerId counts per topic from 0, each call to next()
/// the next one (thread-safe); the timestamp is the wall clock's.
class HeaderCounter {
 public:
  HeaderCounter(std::string manufacturer, std::string serialNumber)
      : manufacturer_(std::move(manufacturer)), serial_(std::move(serialNumber)) {}
  Header next(Topic t);

 private:
  std::string manufacturer_;
  std::string serial_;
  std::array<std::atomic<std::uint32_t>, kTopicCount> counters_{};
};

}  // namespace agv::vda5050
