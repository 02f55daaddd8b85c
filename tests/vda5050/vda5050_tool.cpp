// Test-only tool for tests/vda5050: drives server/vda5050's parsers and writers with JSON lines,
// so the node tests can feed it what npm vda-5050-lib publishes and validate what we write.
// One request per line on stdin, one answer per line on stdout:
//   {"parse":"state","payload":"<text>"}  → {"ok":true,"message":{...as written back}}
//                                         | {"ok":false,"detail":"...","issues":[{pointer,detail}]}
//   {"write":"instantActions","manufacturer":M,"serialNumber":S,"actions":[...]}
//   {"write":"order","manufacturer":M,"serialNumber":S,"order":{orderId, orderUpdateId, nodes,
//   edges}}
//                                         →
//                                         {"ok":true,"topic":T,"qos":Q,"retain":R,"payload":"<text>"}
// Headers come from one HeaderCounter per vehicle for the whole run (headerId counts per topic).
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/vda5050/message_json.hpp"
#include "server/vda5050/rolling_order.hpp"
#include "server/vda5050/topics.hpp"

namespace {

using nlohmann::json;
namespace v = agv::vda5050;

json problem_json(const agv::Problem& p) {
  json issues = json::array();
  for (const agv::Issue& i : p.issues)
    issues.push_back({{"pointer", i.pointer}, {"detail", i.detail}});
  return {{"ok", false}, {"detail", p.detail}, {"issues", issues}};
}

template <class Message, class Parse>
json parsed(const std::string& payload, Parse parse) {
  const agv::Result<Message> m = parse(payload);
  if (!m.ok()) return problem_json(m.problem());
  return {{"ok", true}, {"message", v::to_json(*m)}};
}

json parse_request(const std::string& topic, const std::string& payload) {
  if (topic == "order") return parsed<v::Order>(payload, v::parse_order);
  if (topic == "instantActions")
    return parsed<v::InstantActions>(payload, v::parse_instant_actions);
  if (topic == "state") return parsed<v::State>(payload, v::parse_state);
  if (topic == "visualization") return parsed<v::Visualization>(payload, v::parse_visualization);
  if (topic == "connection") return parsed<v::Connection>(payload, v::parse_connection);
  if (topic == "factsheet") return parsed<v::Factsheet>(payload, v::parse_factsheet);
  return {{"ok", false}, {"detail", "unknown topic " + topic}};
}

class Writer {
 public:
  json write(const json& q) {
    const v::VehicleAddress address{std::string(v::kDefaultInterface), q.value("manufacturer", ""),
                                    q.value("serialNumber", "")};
    if (const agv::Status s = v::check_address(address); !s) return problem_json(s.problem());
    v::HeaderCounter& counter = counter_of(address);
    const std::string what = q.value("write", "");
    if (what == "instantActions") {
      json body = v::to_json(v::InstantActions{counter.next(v::Topic::instantActions), {}});
      body["actions"] = q.value("actions", json::array());
      return published<v::InstantActions>(address, v::Topic::instantActions, body,
                                          v::instant_actions_from_json);
    }
    if (what == "order") {
      json body = q.value("order", json::object());
      const json header = v::to_json(v::Connection{counter.next(v::Topic::order), {}});
      for (const char* k : {"headerId", "timestamp", "version", "manufacturer", "serialNumber"})
        body[k] = header[k];
      return published<v::Order>(address, v::Topic::order, body, v::order_from_json);
    }
    if (what == "rolling") return rolling(address, counter, q);
    return {{"ok", false}, {"detail", "unknown write " + what}};
  }

 private:
  json rolling(const v::VehicleAddress& a, v::HeaderCounter& counter, const json& q) {
    v::OrderOptions options;
    options.mapId = q.value("mapId", "world");
    v::RollingOrder order(q.value("orderId", "order"), options);
    std::vector<v::RoutePoint> points;
    for (const json& p : q.at("points"))
      points.push_back({p.at(0).get<double>(), p.at(1).get<double>()});
    if (const agv::Status s = order.append(points); !s) return problem_json(s.problem());
    json messages = json::array();
    for (const json& n : q.at("releases")) {
      auto m = order.next(n.get<std::size_t>());
      if (!m) continue;
      m->header = counter.next(v::Topic::order);
      messages.push_back({{"topic", v::topic_of(a, v::Topic::order)},
                          {"qos", v::qos_of(v::Topic::order)},
                          {"retain", v::retained(v::Topic::order)},
                          {"payload", v::serialize(*m)}});
    }
    return {{"ok", true}, {"messages", messages}};
  }

  template <class Message, class FromJson>
  json published(const v::VehicleAddress& a, v::Topic t, const json& body, FromJson from_json) {
    const agv::Result<Message> m = from_json(body);
    if (!m.ok()) return problem_json(m.problem());
    return {{"ok", true},
            {"topic", v::topic_of(a, t)},
            {"qos", v::qos_of(t)},
            {"retain", v::retained(t)},
            {"payload", v::serialize(*m)}};
  }
  v::HeaderCounter& counter_of(const v::VehicleAddress& a) {
    const std::string key = a.manufacturer + "/" + a.serialNumber;
    auto it = counters_.find(key);
    if (it == counters_.end())
      it =
          counters_.emplace(key, std::make_unique<v::HeaderCounter>(a.manufacturer, a.serialNumber))
              .first;
    return *it->second;
  }
  std::map<std::string, std::unique_ptr<v::HeaderCounter>> counters_;
};

}  // namespace

int main() {
  Writer writer;
  std::string line;
  while (std::getline(std::cin, line)) {
    if (line.empty()) continue;
    json answer;
    try {
      const json q = json::parse(line);
      if (q.contains("parse"))
        answer =
            parse_request(q.at("parse").get<std::string>(), q.at("payload").get<std::string>());
      else
        answer = writer.write(q);
    } catch (const std::exception& e) {
      answer = {{"ok", false}, {"detail", std::string("bad request: ") + e.what()}};
    }
    std::cout << answer.dump() << '\n';
  }
  return 0;
}
