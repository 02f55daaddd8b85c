#pragma once
// The VDA 5050 2.0 messages as C++ structs: the header every message starts with, order (nodes,
// edges, node positions, actions), instantActions, state, connection, visualization and the part
// of the factsheet the station reads. Field names follow the 2.0 JSON schemas letter for letter
// (docs/vda5050.md); an optional field of the schema is a std::optional here, and a field the
// station never reads but must keep (loads, the factsheet's geometry) is kept as JSON. Parsing
// and writing are in message_json.hpp; no I/O here.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace agv::vda5050 {

/// The protocol version the station speaks and writes into every header.
inline constexpr std::string_view kProtocolVersion = "2.0.0";
/// The largest message accepted (bytes); larger ones are refused before parsing.
inline constexpr std::size_t kMaxMessageBytes = 1 << 20;

/// The header that starts every message. headerId counts per topic and sender.
struct Header {
  std::uint32_t headerId = 0;
  std::string timestamp;  ///< ISO 8601 UTC, "2017-04-15T11:40:03.12Z"
  std::string version;    ///< [Major].[Minor].[Patch]
  std::string manufacturer;
  std::string serialNumber;
  friend bool operator==(const Header&, const Header&) = default;
};

/// An enum of the protocol is its index into the table of its spellings (names<E>()).
enum class BlockingType { NONE, SOFT, HARD };
enum class ConnectionState { ONLINE, OFFLINE, CONNECTIONBROKEN };
enum class ActionStatus { WAITING, INITIALIZING, PAUSED, RUNNING, FINISHED, FAILED };
enum class ErrorLevel { WARNING, FATAL };
enum class InfoLevel { INFO, DEBUG };
enum class OperatingMode { AUTOMATIC, SEMIAUTOMATIC, MANUAL, SERVICE, TEACHIN };
enum class EStop { AUTOACK, MANUAL, REMOTE, NONE };
enum class OrientationType { GLOBAL, TANGENTIAL };

/// The JSON spelling of every value of an enum, in the enum's order.
template <class E>
constexpr auto names();
template <>
constexpr auto names<BlockingType>() {
  return std::array<std::string_view, 3>{"NONE", "SOFT", "HARD"};
}
template <>
constexpr auto names<ConnectionState>() {
  return std::array<std::string_view, 3>{"ONLINE", "OFFLINE", "CONNECTIONBROKEN"};
}
template <>
constexpr auto names<ActionStatus>() {
  return std::array<std::string_view, 6>{"WAITING", "INITIALIZING", "PAUSED",
                                         "RUNNING", "FINISHED",     "FAILED"};
}
template <>
constexpr auto names<ErrorLevel>() {
  return std::array<std::string_view, 2>{"WARNING", "FATAL"};
}
template <>
constexpr auto names<InfoLevel>() {
  return std::array<std::string_view, 2>{"INFO", "DEBUG"};
}
template <>
constexpr auto names<OperatingMode>() {
  return std::array<std::string_view, 5>{"AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE",
                                         "TEACHIN"};
}
template <>
constexpr auto names<EStop>() {
  return std::array<std::string_view, 4>{"AUTOACK", "MANUAL", "REMOTE", "NONE"};
}
template <>
constexpr auto names<OrientationType>() {
  return std::array<std::string_view, 2>{"GLOBAL", "TANGENTIAL"};
}

/// The JSON spelling of an enum value.
template <class E>
constexpr std::string_view name_of(E value) {
  return names<E>()[static_cast<std::size_t>(value)];
}

/// An action parameter's value: the schema allows array, boolean, number or string.
struct ActionParameter {
  std::string key;
  nlohmann::json value;
  friend bool operator==(const ActionParameter&, const ActionParameter&) = default;
};

/// An action on a node, an edge, or sent as an instant action.
struct Action {
  std::string actionType;  ///< e.g. "startPause", "stopPause", "cancelOrder", "pick"
  std::string actionId;
  std::optional<std::string> actionDescription;
  BlockingType blockingType = BlockingType::NONE;
  std::vector<ActionParameter> actionParameters;  ///< empty = absent
  friend bool operator==(const Action&, const Action&) = default;
};

/// A position on a map in world coordinates (m, rad).
struct NodePosition {
  double x = 0.0;
  double y = 0.0;
  std::optional<double> theta;               ///< [-pi, pi]
  std::optional<double> allowedDeviationXy;  ///< m, >= 0 (the schema's spelling)
  std::optional<double> allowedDeviationTheta;
  std::string mapId;
  std::optional<std::string> mapDescription;
  friend bool operator==(const NodePosition&, const NodePosition&) = default;
};

struct ControlPoint {
  double x = 0.0;
  double y = 0.0;
  std::optional<double> weight;  ///< 1.0 when absent
  friend bool operator==(const ControlPoint&, const ControlPoint&) = default;
};

/// An edge's trajectory as a NURBS.
struct Trajectory {
  std::int64_t degree = 1;         ///< >= 1
  std::vector<double> knotVector;  ///< each in [0, 1]
  std::vector<ControlPoint> controlPoints;
  friend bool operator==(const Trajectory&, const Trajectory&) = default;
};

struct Node {
  std::string nodeId;
  std::uint32_t sequenceId = 0;
  std::optional<std::string> nodeDescription;
  bool released = false;  ///< true: base; false: horizon
  std::optional<NodePosition> nodePosition;
  std::vector<Action> actions;
  friend bool operator==(const Node&, const Node&) = default;
};

struct Edge {
  std::string edgeId;
  std::uint32_t sequenceId = 0;
  std::optional<std::string> edgeDescription;
  bool released = false;
  std::string startNodeId;
  std::string endNodeId;
  std::optional<double> maxSpeed;  ///< m/s
  std::optional<double> maxHeight;
  std::optional<double> minHeight;
  std::optional<double> orientation;  ///< [-pi, pi]
  std::optional<OrientationType> orientationType;
  std::optional<std::string> direction;
  std::optional<bool> rotationAllowed;
  std::optional<double> maxRotationSpeed;
  std::optional<double> length;
  std::optional<Trajectory> trajectory;
  std::vector<Action> actions;
  friend bool operator==(const Edge&, const Edge&) = default;
};

/// Master control → vehicle: the graph to traverse (base = released, horizon = not released).
struct Order {
  Header header;
  std::string orderId;
  std::uint32_t orderUpdateId = 0;
  std::optional<std::string> zoneSetId;
  std::vector<Node> nodes;
  std::vector<Edge> edges;
  friend bool operator==(const Order&, const Order&) = default;
};

/// Master control → vehicle: actions to run now. Written under the key `actions` (2.0); the 1.1
/// key `instantActions` is accepted on input.
struct InstantActions {
  Header header;
  std::vector<Action> actions;
  friend bool operator==(const InstantActions&, const InstantActions&) = default;
};

struct AgvPosition {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
  std::string mapId;
  std::optional<std::string> mapDescription;
  bool positionInitialized = false;
  std::optional<double> localizationScore;  ///< [0, 1]
  std::optional<double> deviationRange;     ///< m
  friend bool operator==(const AgvPosition&, const AgvPosition&) = default;
};

/// Velocity in vehicle coordinates (m/s, rad/s); every field optional.
struct Velocity {
  std::optional<double> vx;
  std::optional<double> vy;
  std::optional<double> omega;
  friend bool operator==(const Velocity&, const Velocity&) = default;
};

struct NodeState {
  std::string nodeId;
  std::uint32_t sequenceId = 0;
  std::optional<std::string> nodeDescription;
  std::optional<NodePosition> nodePosition;
  bool released = false;
  friend bool operator==(const NodeState&, const NodeState&) = default;
};

struct EdgeState {
  std::string edgeId;
  std::uint32_t sequenceId = 0;
  std::optional<std::string> edgeDescription;
  bool released = false;
  std::optional<Trajectory> trajectory;
  friend bool operator==(const EdgeState&, const EdgeState&) = default;
};

struct ActionState {
  std::string actionId;
  std::optional<std::string> actionType;
  std::optional<std::string> actionDescription;
  ActionStatus actionStatus = ActionStatus::WAITING;
  std::optional<std::string> resultDescription;
  friend bool operator==(const ActionState&, const ActionState&) = default;
};

/// A key/value that says what an error or information refers to (e.g. orderId, nodeId).
struct Reference {
  std::string referenceKey;
  std::string referenceValue;
  friend bool operator==(const Reference&, const Reference&) = default;
};

/// An error the vehicle reports, in its own words (errorType, errorDescription).
struct Error {
  std::string errorType;
  std::vector<Reference> errorReferences;
  std::optional<std::string> errorDescription;
  ErrorLevel errorLevel = ErrorLevel::WARNING;
  friend bool operator==(const Error&, const Error&) = default;
};

struct Information {
  std::string infoType;
  std::vector<Reference> infoReferences;
  std::optional<std::string> infoDescription;
  InfoLevel infoLevel = InfoLevel::INFO;
  friend bool operator==(const Information&, const Information&) = default;
};

struct BatteryState {
  double batteryCharge = 0.0;  ///< %
  std::optional<double> batteryVoltage;
  std::optional<std::int64_t> batteryHealth;  ///< 0..100
  bool charging = false;
  std::optional<double> reach;  ///< m
  friend bool operator==(const BatteryState&, const BatteryState&) = default;
};

struct SafetyState {
  EStop eStop = EStop::NONE;
  bool fieldViolation = false;
  friend bool operator==(const SafetyState&, const SafetyState&) = default;
};

/// Vehicle → master control: the order's progress, position, errors.
struct State {
  Header header;
  std::string orderId;
  std::uint32_t orderUpdateId = 0;
  std::optional<std::string> zoneSetId;
  std::string lastNodeId;
  std::uint32_t lastNodeSequenceId = 0;
  bool driving = false;
  std::optional<bool> paused;
  std::optional<bool> newBaseRequest;
  std::optional<double> distanceSinceLastNode;
  OperatingMode operatingMode = OperatingMode::AUTOMATIC;
  std::vector<NodeState> nodeStates;
  std::vector<EdgeState> edgeStates;
  std::optional<AgvPosition> agvPosition;
  std::optional<Velocity> velocity;
  std::optional<nlohmann::json> loads;  ///< the array as sent; the station does not read it
  std::vector<ActionState> actionStates;
  BatteryState batteryState;
  std::vector<Error> errors;
  std::vector<Information> information;  ///< empty = absent
  SafetyState safetyState;
  friend bool operator==(const State&, const State&) = default;
};

/// Vehicle (or the broker, as its last will) → master control.
struct Connection {
  Header header;
  ConnectionState connectionState = ConnectionState::ONLINE;
  friend bool operator==(const Connection&, const Connection&) = default;
};

/// Vehicle → visualization: position and velocity at a higher rate than state.
struct Visualization {
  Header header;
  std::optional<AgvPosition> agvPosition;
  std::optional<Velocity> velocity;
  friend bool operator==(const Visualization&, const Visualization&) = default;
};

/// The factsheet's type specification.
struct TypeSpecification {
  std::string seriesName;
  std::optional<std::string> seriesDescription;
  std::string agvKinematic;  ///< DIFF, OMNI, THREEWHEEL
  std::string agvClass;      ///< FORKLIFT, CONVEYOR, TUGGER, CARRIER
  double maxLoadMass = 0.0;  ///< kg
  std::vector<std::string> localizationTypes;
  std::vector<std::string> navigationTypes;
  friend bool operator==(const TypeSpecification&, const TypeSpecification&) = default;
};

/// The factsheet's physical parameters (m, m/s, m/s²).
struct PhysicalParameters {
  double speedMin = 0.0;
  double speedMax = 0.0;
  double accelerationMax = 0.0;
  double decelerationMax = 0.0;
  std::optional<double> heightMin;
  double heightMax = 0.0;
  double width = 0.0;
  double length = 0.0;
  friend bool operator==(const PhysicalParameters&, const PhysicalParameters&) = default;
};

/// Vehicle → master control: what the vehicle is. The station reads the type and the physical
/// parameters; the other sections are kept as the JSON objects they are.
struct Factsheet {
  Header header;
  TypeSpecification typeSpecification;
  PhysicalParameters physicalParameters;
  nlohmann::json protocolLimits = nlohmann::json::object();
  nlohmann::json protocolFeatures = nlohmann::json::object();
  nlohmann::json agvGeometry = nlohmann::json::object();
  nlohmann::json loadSpecification = nlohmann::json::object();
  std::optional<nlohmann::json> localizationParameters;
  friend bool operator==(const Factsheet&, const Factsheet&) = default;
};

}  // namespace agv::vda5050
