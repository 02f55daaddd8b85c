// Writing the VDA 5050 2.0 messages as JSON: every required field, and an optional one only when
// it is set, under the 2.0 schemas' names (instantActions under `actions`, always).
#include <string>

#include "server/vda5050/message_json.hpp"

namespace agv::vda5050 {

namespace {

using nlohmann::json;

template <class T>
void put(json& j, const char* key, const std::optional<T>& value) {
  if (value) j[key] = *value;
}

template <class E>
std::string text_of(E value) {
  return std::string(name_of(value));
}

json header_json(const Header& h) {
  return json{{"headerId", h.headerId},
              {"timestamp", h.timestamp},
              {"version", h.version},
              {"manufacturer", h.manufacturer},
              {"serialNumber", h.serialNumber}};
}

json action_json(const Action& a) {
  json j{{"actionType", a.actionType},
         {"actionId", a.actionId},
         {"blockingType", text_of(a.blockingType)}};
  put(j, "actionDescription", a.actionDescription);
  if (!a.actionParameters.empty()) {
    json params = json::array();
    for (const ActionParameter& p : a.actionParameters)
      params.push_back({{"key", p.key}, {"value", p.value}});
    j["actionParameters"] = std::move(params);
  }
  return j;
}

json actions_json(const std::vector<Action>& actions) {
  json out = json::array();
  for (const Action& a : actions) out.push_back(action_json(a));
  return out;
}

json node_position_json(const NodePosition& p) {
  json j{{"x", p.x}, {"y", p.y}, {"mapId", p.mapId}};
  put(j, "theta", p.theta);
  put(j, "allowedDeviationXy", p.allowedDeviationXy);
  put(j, "allowedDeviationTheta", p.allowedDeviationTheta);
  put(j, "mapDescription", p.mapDescription);
  return j;
}

json trajectory_json(const Trajectory& t) {
  json points = json::array();
  for (const ControlPoint& c : t.controlPoints) {
    json p{{"x", c.x}, {"y", c.y}};
    put(p, "weight", c.weight);
    points.push_back(std::move(p));
  }
  return json{{"degree", t.degree}, {"knotVector", t.knotVector}, {"controlPoints", points}};
}

json node_json(const Node& n) {
  json j{{"nodeId", n.nodeId},
         {"sequenceId", n.sequenceId},
         {"released", n.released},
         {"actions", actions_json(n.actions)}};
  put(j, "nodeDescription", n.nodeDescription);
  if (n.nodePosition) j["nodePosition"] = node_position_json(*n.nodePosition);
  return j;
}

json edge_json(const Edge& e) {
  json j{{"edgeId", e.edgeId},       {"sequenceId", e.sequenceId},
         {"released", e.released},   {"startNodeId", e.startNodeId},
         {"endNodeId", e.endNodeId}, {"actions", actions_json(e.actions)}};
  put(j, "edgeDescription", e.edgeDescription);
  put(j, "maxSpeed", e.maxSpeed);
  put(j, "maxHeight", e.maxHeight);
  put(j, "minHeight", e.minHeight);
  put(j, "orientation", e.orientation);
  if (e.orientationType) j["orientationType"] = text_of(*e.orientationType);
  put(j, "direction", e.direction);
  put(j, "rotationAllowed", e.rotationAllowed);
  put(j, "maxRotationSpeed", e.maxRotationSpeed);
  put(j, "length", e.length);
  if (e.trajectory) j["trajectory"] = trajectory_json(*e.trajectory);
  return j;
}

json agv_position_json(const AgvPosition& p) {
  json j{{"x", p.x},
         {"y", p.y},
         {"theta", p.theta},
         {"mapId", p.mapId},
         {"positionInitialized", p.positionInitialized}};
  put(j, "mapDescription", p.mapDescription);
  put(j, "localizationScore", p.localizationScore);
  put(j, "deviationRange", p.deviationRange);
  return j;
}

json velocity_json(const Velocity& v) {
  json j = json::object();
  put(j, "vx", v.vx);
  put(j, "vy", v.vy);
  put(j, "omega", v.omega);
  return j;
}

json references_json(const std::vector<Reference>& refs) {
  json out = json::array();
  for (const Reference& r : refs)
    out.push_back({{"referenceKey", r.referenceKey}, {"referenceValue", r.referenceValue}});
  return out;
}

json error_json(const Error& e) {
  json j{{"errorType", e.errorType}, {"errorLevel", text_of(e.errorLevel)}};
  if (!e.errorReferences.empty()) j["errorReferences"] = references_json(e.errorReferences);
  put(j, "errorDescription", e.errorDescription);
  return j;
}

json information_json(const Information& i) {
  json j{{"infoType", i.infoType}, {"infoLevel", text_of(i.infoLevel)}};
  if (!i.infoReferences.empty()) j["infoReferences"] = references_json(i.infoReferences);
  put(j, "infoDescription", i.infoDescription);
  return j;
}

json battery_json(const BatteryState& b) {
  json j{{"batteryCharge", b.batteryCharge}, {"charging", b.charging}};
  put(j, "batteryVoltage", b.batteryVoltage);
  put(j, "batteryHealth", b.batteryHealth);
  put(j, "reach", b.reach);
  return j;
}

json node_states_json(const std::vector<NodeState>& states) {
  json out = json::array();
  for (const NodeState& n : states) {
    json j{{"nodeId", n.nodeId}, {"sequenceId", n.sequenceId}, {"released", n.released}};
    put(j, "nodeDescription", n.nodeDescription);
    if (n.nodePosition) j["nodePosition"] = node_position_json(*n.nodePosition);
    out.push_back(std::move(j));
  }
  return out;
}

json edge_states_json(const std::vector<EdgeState>& states) {
  json out = json::array();
  for (const EdgeState& e : states) {
    json j{{"edgeId", e.edgeId}, {"sequenceId", e.sequenceId}, {"released", e.released}};
    put(j, "edgeDescription", e.edgeDescription);
    if (e.trajectory) j["trajectory"] = trajectory_json(*e.trajectory);
    out.push_back(std::move(j));
  }
  return out;
}

json action_states_json(const std::vector<ActionState>& states) {
  json out = json::array();
  for (const ActionState& a : states) {
    json j{{"actionId", a.actionId}, {"actionStatus", text_of(a.actionStatus)}};
    put(j, "actionType", a.actionType);
    put(j, "actionDescription", a.actionDescription);
    put(j, "resultDescription", a.resultDescription);
    out.push_back(std::move(j));
  }
  return out;
}

}  // namespace

json to_json(const Order& m) {
  json j = header_json(m.header);
  j["orderId"] = m.orderId;
  j["orderUpdateId"] = m.orderUpdateId;
  put(j, "zoneSetId", m.zoneSetId);
  json nodes = json::array();
  for (const Node& n : m.nodes) nodes.push_back(node_json(n));
  json edges = json::array();
  for (const Edge& e : m.edges) edges.push_back(edge_json(e));
  j["nodes"] = std::move(nodes);
  j["edges"] = std::move(edges);
  return j;
}

json to_json(const InstantActions& m) {
  json j = header_json(m.header);
  j["actions"] = actions_json(m.actions);
  return j;
}

json to_json(const State& m) {
  json j = header_json(m.header);
  j["orderId"] = m.orderId;
  j["orderUpdateId"] = m.orderUpdateId;
  put(j, "zoneSetId", m.zoneSetId);
  j["lastNodeId"] = m.lastNodeId;
  j["lastNodeSequenceId"] = m.lastNodeSequenceId;
  j["driving"] = m.driving;
  put(j, "paused", m.paused);
  put(j, "newBaseRequest", m.newBaseRequest);
  put(j, "distanceSinceLastNode", m.distanceSinceLastNode);
  j["operatingMode"] = text_of(m.operatingMode);
  j["nodeStates"] = node_states_json(m.nodeStates);
  j["edgeStates"] = edge_states_json(m.edgeStates);
  if (m.agvPosition) j["agvPosition"] = agv_position_json(*m.agvPosition);
  if (m.velocity) j["velocity"] = velocity_json(*m.velocity);
  put(j, "loads", m.loads);
  j["actionStates"] = action_states_json(m.actionStates);
  j["batteryState"] = battery_json(m.batteryState);
  json errors = json::array();
  for (const Error& e : m.errors) errors.push_back(error_json(e));
  j["errors"] = std::move(errors);
  if (!m.information.empty()) {
    json info = json::array();
    for (const Information& i : m.information) info.push_back(information_json(i));
    j["information"] = std::move(info);
  }
  j["safetyState"] = {{"eStop", text_of(m.safetyState.eStop)},
                      {"fieldViolation", m.safetyState.fieldViolation}};
  return j;
}

json to_json(const Connection& m) {
  json j = header_json(m.header);
  j["connectionState"] = text_of(m.connectionState);
  return j;
}

json to_json(const Visualization& m) {
  json j = header_json(m.header);
  if (m.agvPosition) j["agvPosition"] = agv_position_json(*m.agvPosition);
  if (m.velocity) j["velocity"] = velocity_json(*m.velocity);
  return j;
}

json to_json(const Factsheet& m) {
  json j = header_json(m.header);
  const TypeSpecification& t = m.typeSpecification;
  j["typeSpecification"] = {{"seriesName", t.seriesName},
                            {"agvKinematic", t.agvKinematic},
                            {"agvClass", t.agvClass},
                            {"maxLoadMass", t.maxLoadMass},
                            {"localizationTypes", t.localizationTypes},
                            {"navigationTypes", t.navigationTypes}};
  put(j["typeSpecification"], "seriesDescription", t.seriesDescription);
  const PhysicalParameters& p = m.physicalParameters;
  j["physicalParameters"] = {{"speedMin", p.speedMin},
                             {"speedMax", p.speedMax},
                             {"accelerationMax", p.accelerationMax},
                             {"decelerationMax", p.decelerationMax},
                             {"heightMax", p.heightMax},
                             {"width", p.width},
                             {"length", p.length}};
  put(j["physicalParameters"], "heightMin", p.heightMin);
  j["protocolLimits"] = m.protocolLimits;
  j["protocolFeatures"] = m.protocolFeatures;
  j["agvGeometry"] = m.agvGeometry;
  j["loadSpecification"] = m.loadSpecification;
  put(j, "localizationParameters", m.localizationParameters);
  return j;
}

}  // namespace agv::vda5050
