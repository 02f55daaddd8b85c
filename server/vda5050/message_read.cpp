// Parsing the VDA 5050 2.0 messages: one reader per object of the schemas, each reporting every
// mistake at its JSON Pointer (json_reader.hpp), so a message is either wholly valid or refused
// with the list of what is wrong.
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include "server/vda5050/json_reader.hpp"
#include "server/vda5050/message_json.hpp"

namespace agv::vda5050 {

namespace {

using detail::element;
using detail::ObjectReader;
using nlohmann::json;

// The schemas bound angles by pi written to 11 decimals; a vehicle that sends M_PI is right.
constexpr double kPiBound = 3.14159265359;

/// Calls `read(element_reader)` for each element of the array at `key` and collects the results.
template <class T, class ReadOne>
std::vector<T> read_list(const ObjectReader& r, std::string_view key, bool required,
                         ReadOne read_one) {
  std::vector<T> out;
  const json* a = r.array(key, required);
  if (a == nullptr) return out;
  const std::string pointer = r.pointer_of(key);
  out.reserve(a->size());
  for (std::size_t i = 0; i < a->size(); ++i)
    out.push_back(read_one(element(*a, i, pointer, r.issues())));
  return out;
}

std::vector<ActionParameter> read_action_parameters(const ObjectReader& r) {
  return read_list<ActionParameter>(r, "actionParameters", false, [](const ObjectReader& p) {
    ActionParameter out;
    out.key = p.string("key");
    const json* v = p.find("value");
    if (v == nullptr) {
      if (p.is_object()) p.add("value", "is required");
    } else if (v->is_array() || v->is_boolean() || v->is_number() || v->is_string()) {
      out.value = *v;
    } else {
      p.add("value", "must be an array, boolean, number or string");
    }
    return out;
  });
}

/// `instant`: an instant action of the 2.0.0 instantActions schema may name its type
/// `actionName` (the text and every other schema say `actionType`); both are read.
Action read_action(const ObjectReader& r, bool instant) {
  Action a;
  if (instant && r.find("actionType") == nullptr && r.find("actionName") != nullptr)
    a.actionType = r.string("actionName");
  else
    a.actionType = r.string("actionType");
  a.actionId = r.string("actionId");
  a.actionDescription = r.optional_string("actionDescription");
  a.blockingType = r.enumeration<BlockingType>("blockingType");
  a.actionParameters = read_action_parameters(r);
  return a;
}

std::vector<Action> read_actions(const ObjectReader& r, std::string_view key, bool required,
                                 bool instant = false) {
  return read_list<Action>(r, key, required,
                           [instant](const ObjectReader& e) { return read_action(e, instant); });
}

NodePosition read_node_position(const ObjectReader& r) {
  NodePosition p;
  p.x = r.number("x");
  p.y = r.number("y");
  p.theta = r.optional_number("theta", -kPiBound, kPiBound);
  p.allowedDeviationXy = r.optional_number("allowedDeviationXy", 0.0);
  p.allowedDeviationTheta = r.optional_number("allowedDeviationTheta", -kPiBound, kPiBound);
  p.mapId = r.string("mapId");
  p.mapDescription = r.optional_string("mapDescription");
  return p;
}

std::optional<NodePosition> read_optional_node_position(const ObjectReader& r) {
  const json* v = r.object("nodePosition", false);
  if (v == nullptr) return std::nullopt;
  return read_node_position(ObjectReader(*v, r.pointer_of("nodePosition"), r.issues()));
}

std::optional<Trajectory> read_trajectory(const ObjectReader& parent) {
  const json* v = parent.object("trajectory", false);
  if (v == nullptr) return std::nullopt;
  const ObjectReader r(*v, parent.pointer_of("trajectory"), parent.issues());
  Trajectory t;
  t.degree = r.integer("degree", 1, std::numeric_limits<std::int32_t>::max());
  if (const json* knots = r.array("knotVector", true)) {
    for (std::size_t i = 0; i < knots->size(); ++i) {
      const json& k = (*knots)[i];
      if (k.is_number() && k.get<double>() >= 0.0 && k.get<double>() <= 1.0)
        t.knotVector.push_back(k.get<double>());
      else
        r.issues().push_back(
            {r.pointer_of("knotVector") + "/" + std::to_string(i), "must be a number in [0, 1]"});
    }
  }
  t.controlPoints = read_list<ControlPoint>(r, "controlPoints", true, [](const ObjectReader& c) {
    return ControlPoint{c.number("x"), c.number("y"), c.optional_number("weight")};
  });
  return t;
}

Node read_node(const ObjectReader& r) {
  Node n;
  n.nodeId = r.string("nodeId");
  n.sequenceId = r.uint32("sequenceId");
  n.nodeDescription = r.optional_string("nodeDescription");
  n.released = r.boolean("released");
  n.nodePosition = read_optional_node_position(r);
  n.actions = read_actions(r, "actions", true);
  return n;
}

Edge read_edge(const ObjectReader& r) {
  Edge e;
  e.edgeId = r.string("edgeId");
  e.sequenceId = r.uint32("sequenceId");
  e.edgeDescription = r.optional_string("edgeDescription");
  e.released = r.boolean("released");
  e.startNodeId = r.string("startNodeId");
  e.endNodeId = r.string("endNodeId");
  e.maxSpeed = r.optional_number("maxSpeed");
  e.maxHeight = r.optional_number("maxHeight");
  e.minHeight = r.optional_number("minHeight");
  e.orientation = r.optional_number("orientation", -kPiBound, kPiBound);
  e.orientationType = r.optional_enumeration<OrientationType>("orientationType");
  e.direction = r.optional_string("direction");
  e.rotationAllowed = r.optional_boolean("rotationAllowed");
  e.maxRotationSpeed = r.optional_number("maxRotationSpeed");
  e.length = r.optional_number("length");
  e.trajectory = read_trajectory(r);
  e.actions = read_actions(r, "actions", true);
  return e;
}

std::optional<AgvPosition> read_agv_position(const ObjectReader& parent) {
  const json* v = parent.object("agvPosition", false);
  if (v == nullptr) return std::nullopt;
  const ObjectReader r(*v, parent.pointer_of("agvPosition"), parent.issues());
  AgvPosition p;
  p.x = r.number("x");
  p.y = r.number("y");
  p.theta = r.number("theta", -kPiBound, kPiBound);
  p.mapId = r.string("mapId");
  p.mapDescription = r.optional_string("mapDescription");
  p.positionInitialized = r.boolean("positionInitialized");
  p.localizationScore = r.optional_number("localizationScore", 0.0, 1.0);
  p.deviationRange = r.optional_number("deviationRange");
  return p;
}

std::optional<Velocity> read_velocity(const ObjectReader& parent) {
  const json* v = parent.object("velocity", false);
  if (v == nullptr) return std::nullopt;
  const ObjectReader r(*v, parent.pointer_of("velocity"), parent.issues());
  return Velocity{r.optional_number("vx"), r.optional_number("vy"), r.optional_number("omega")};
}

std::vector<Reference> read_references(const ObjectReader& r, std::string_view key) {
  return read_list<Reference>(r, key, false, [](const ObjectReader& e) {
    return Reference{e.string("referenceKey"), e.string("referenceValue")};
  });
}

std::vector<Error> read_errors(const ObjectReader& r) {
  return read_list<Error>(r, "errors", true, [](const ObjectReader& e) {
    Error out;
    out.errorType = e.string("errorType");
    out.errorReferences = read_references(e, "errorReferences");
    out.errorDescription = e.optional_string("errorDescription");
    out.errorLevel = e.enumeration<ErrorLevel>("errorLevel");
    return out;
  });
}

std::vector<Information> read_information(const ObjectReader& r) {
  return read_list<Information>(r, "information", false, [](const ObjectReader& e) {
    Information out;
    out.infoType = e.string("infoType");
    out.infoReferences = read_references(e, "infoReferences");
    out.infoDescription = e.optional_string("infoDescription");
    out.infoLevel = e.enumeration<InfoLevel>("infoLevel");
    return out;
  });
}

BatteryState read_battery(const ObjectReader& parent) {
  BatteryState b;
  const json* v = parent.object("batteryState", true);
  if (v == nullptr) return b;
  const ObjectReader r(*v, parent.pointer_of("batteryState"), parent.issues());
  b.batteryCharge = r.number("batteryCharge");
  b.batteryVoltage = r.optional_number("batteryVoltage");
  b.batteryHealth = r.optional_integer("batteryHealth", 0, 100);
  b.charging = r.boolean("charging");
  b.reach = r.optional_number("reach", 0.0);
  return b;
}

SafetyState read_safety(const ObjectReader& parent) {
  SafetyState s;
  const json* v = parent.object("safetyState", true);
  if (v == nullptr) return s;
  const ObjectReader r(*v, parent.pointer_of("safetyState"), parent.issues());
  s.eStop = r.enumeration<EStop>("eStop");
  s.fieldViolation = r.boolean("fieldViolation");
  return s;
}

/// The order progress of a state: node, edge and action states.
void read_progress(const ObjectReader& r, State& s) {
  s.nodeStates = read_list<NodeState>(r, "nodeStates", true, [](const ObjectReader& e) {
    NodeState n;
    n.nodeId = e.string("nodeId");
    n.sequenceId = e.uint32("sequenceId");
    n.nodeDescription = e.optional_string("nodeDescription");
    n.nodePosition = read_optional_node_position(e);
    n.released = e.boolean("released");
    return n;
  });
  s.edgeStates = read_list<EdgeState>(r, "edgeStates", true, [](const ObjectReader& e) {
    EdgeState out;
    out.edgeId = e.string("edgeId");
    out.sequenceId = e.uint32("sequenceId");
    out.edgeDescription = e.optional_string("edgeDescription");
    out.released = e.boolean("released");
    out.trajectory = read_trajectory(e);
    return out;
  });
  s.actionStates = read_list<ActionState>(r, "actionStates", true, [](const ObjectReader& e) {
    ActionState a;
    a.actionId = e.string("actionId");
    a.actionType = e.optional_string("actionType");
    a.actionDescription = e.optional_string("actionDescription");
    a.actionStatus = e.enumeration<ActionStatus>("actionStatus");
    a.resultDescription = e.optional_string("resultDescription");
    return a;
  });
}

std::vector<std::string> read_strings(const ObjectReader& r, std::string_view key) {
  std::vector<std::string> out;
  const json* a = r.array(key, true);
  if (a == nullptr) return out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    if ((*a)[i].is_string())
      out.push_back((*a)[i].get<std::string>());
    else
      r.issues().push_back({r.pointer_of(key) + "/" + std::to_string(i), "must be a string"});
  }
  return out;
}

TypeSpecification read_type_specification(const ObjectReader& parent) {
  TypeSpecification t;
  const json* v = parent.object("typeSpecification", true);
  if (v == nullptr) return t;
  const ObjectReader r(*v, parent.pointer_of("typeSpecification"), parent.issues());
  t.seriesName = r.string("seriesName");
  t.seriesDescription = r.optional_string("seriesDescription");
  t.agvKinematic = r.string("agvKinematic");
  t.agvClass = r.string("agvClass");
  t.maxLoadMass = r.number("maxLoadMass");
  t.localizationTypes = read_strings(r, "localizationTypes");
  t.navigationTypes = read_strings(r, "navigationTypes");
  return t;
}

PhysicalParameters read_physical_parameters(const ObjectReader& parent) {
  PhysicalParameters p;
  const json* v = parent.object("physicalParameters", true);
  if (v == nullptr) return p;
  const ObjectReader r(*v, parent.pointer_of("physicalParameters"), parent.issues());
  p.speedMin = r.number("speedMin");
  p.speedMax = r.number("speedMax");
  p.accelerationMax = r.number("accelerationMax");
  p.decelerationMax = r.number("decelerationMax");
  p.heightMin = r.optional_number("heightMin");
  p.heightMax = r.number("heightMax");
  p.width = r.number("width");
  p.length = r.number("length");
  return p;
}

/// A section of the factsheet kept as the object it is.
json read_kept_object(const ObjectReader& r, std::string_view key, bool required) {
  const json* v = r.object(key, required);
  return v == nullptr ? json::object() : *v;
}

template <class Message, class FromJson>
Result<Message> parse_with(std::string_view text, FromJson from_json) {
  Result<json> doc = detail::parse_document(text);
  if (!doc) return std::move(doc).take_problem();
  return from_json(*doc);
}

}  // namespace

Result<Order> order_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  Order o;
  o.header = detail::read_header(r);
  o.orderId = r.string("orderId");
  o.orderUpdateId = r.uint32("orderUpdateId");
  o.zoneSetId = r.optional_string("zoneSetId");
  o.nodes = read_list<Node>(r, "nodes", true, read_node);
  o.edges = read_list<Edge>(r, "edges", true, read_edge);
  return detail::finish(std::move(o), std::move(issues), "order");
}

Result<InstantActions> instant_actions_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  InstantActions m;
  m.header = detail::read_header(r);
  // 2.0 names the list `actions`; 1.1 (and vda-5050-lib 1.4) `instantActions`.
  const bool legacy = r.find("actions") == nullptr && r.find("instantActions") != nullptr;
  m.actions = read_actions(r, legacy ? "instantActions" : "actions", true, true);
  return detail::finish(std::move(m), std::move(issues), "instantActions");
}

Result<State> state_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  State s;
  s.header = detail::read_header(r);
  s.orderId = r.string("orderId");
  s.orderUpdateId = r.uint32("orderUpdateId");
  s.zoneSetId = r.optional_string("zoneSetId");
  s.lastNodeId = r.string("lastNodeId");
  s.lastNodeSequenceId = r.uint32("lastNodeSequenceId");
  s.driving = r.boolean("driving");
  s.paused = r.optional_boolean("paused");
  s.newBaseRequest = r.optional_boolean("newBaseRequest");
  s.distanceSinceLastNode = r.optional_number("distanceSinceLastNode");
  s.operatingMode = r.enumeration<OperatingMode>("operatingMode");
  read_progress(r, s);
  s.agvPosition = read_agv_position(r);
  s.velocity = read_velocity(r);
  if (const json* loads = r.array("loads", false)) s.loads = *loads;
  s.batteryState = read_battery(r);
  s.errors = read_errors(r);
  s.information = read_information(r);
  s.safetyState = read_safety(r);
  return detail::finish(std::move(s), std::move(issues), "state");
}

Result<Connection> connection_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  Connection c;
  c.header = detail::read_header(r);
  c.connectionState = r.enumeration<ConnectionState>("connectionState");
  return detail::finish(std::move(c), std::move(issues), "connection");
}

Result<Visualization> visualization_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  Visualization v;
  v.header = detail::read_header(r);
  v.agvPosition = read_agv_position(r);
  v.velocity = read_velocity(r);
  return detail::finish(std::move(v), std::move(issues), "visualization");
}

Result<Factsheet> factsheet_from_json(const json& j) {
  std::vector<Issue> issues;
  const ObjectReader r(j, "", issues);
  Factsheet f;
  f.header = detail::read_header(r);
  f.typeSpecification = read_type_specification(r);
  f.physicalParameters = read_physical_parameters(r);
  f.protocolLimits = read_kept_object(r, "protocolLimits", true);
  f.protocolFeatures = read_kept_object(r, "protocolFeatures", true);
  f.agvGeometry = read_kept_object(r, "agvGeometry", true);
  f.loadSpecification = read_kept_object(r, "loadSpecification", true);
  if (const json* v = r.object("localizationParameters", false)) f.localizationParameters = *v;
  return detail::finish(std::move(f), std::move(issues), "factsheet");
}

Result<Order> parse_order(std::string_view text) {
  return parse_with<Order>(text, order_from_json);
}
Result<InstantActions> parse_instant_actions(std::string_view text) {
  return parse_with<InstantActions>(text, instant_actions_from_json);
}
Result<State> parse_state(std::string_view text) {
  return parse_with<State>(text, state_from_json);
}
Result<Connection> parse_connection(std::string_view text) {
  return parse_with<Connection>(text, connection_from_json);
}
Result<Visualization> parse_visualization(std::string_view text) {
  return parse_with<Visualization>(text, visualization_from_json);
}
Result<Factsheet> parse_factsheet(std::string_view text) {
  return parse_with<Factsheet>(text, factsheet_from_json);
}

}  // namespace agv::vda5050
