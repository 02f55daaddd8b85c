#pragma once
// `agv-station serve`: the ground station. Station is the whole server in-process (tests start
// it on port 0); run_serve adds signal handling around it.
#include <memory>
#include <string>
#include <vector>

namespace agv {

struct ServeOptions {
  std::string http = "127.0.0.1:8080";  ///< HOST:PORT; port 0 = any free port
  std::string db = "agv-station.db";
  std::string web;           ///< "" = AGV_SOURCE_DIR/web
  std::string scenario;      ///< "" = AGV_SOURCE_DIR/sim/scenarios/paper.json
  std::string scenario_dir;  ///< "" = the default scenario's directory
  /// The station's own token, an admin token beside the named ones of the database
  /// (`agv-station token`); "" = $AGV_STATION_TOKEN, else the token file.
  std::string token;
  /// The name the station's own token acts as: recorded with its operator actions.
  std::string token_name = "operator";
  double speed = 1.0;        ///< real time × speed; 0 = as fast as possible
  std::size_t max_runs = 4;  ///< runs at once (disjoint vehicle sets), >= 1
  unsigned threads = 0;      ///< threads per run's simulation step; 0 = every core
  std::vector<std::string> allow_origins;
  /// UDP vehicle sources (docs/mavlink.md, docs/udp-protocol.md): HOST:PORT to bind, port 0 = any
  /// free port, "off" = none. The struct defaults to off (in-process tests); the serve flags
  /// default to the ground-station conventions 127.0.0.1:14550 and 127.0.0.1:14560.
  std::string mavlink_udp = "off";
  std::string json_udp = "off";
  /// The live Foxglove WebSocket endpoint (docs/foxglove.md): HOST:PORT, port 0 = any free
  /// port, "off" (the default) = none.
  std::string foxglove = "off";
  /// VDA 5050 vehicles over MQTT (docs/vda5050.md): the broker, `mqtt://HOST:PORT` or
  /// `mqtts://HOST:PORT` (TLS); credentials from AGV_MQTT_USERNAME / AGV_MQTT_PASSWORD; "off"
  /// (the default) = none.
  std::string mqtt = "off";
};

/// "max" → 0, a number >= 0 → itself; nullopt-like -1 for anything else.
double parse_speed(const std::string& text);

class Station {
 public:
  /// Opens the database (marking runs a previous process left unfinished as aborted), loads the
  /// scenarios, starts the simulation thread and the HTTP server. Null + *error on failure.
  static std::unique_ptr<Station> start(const ServeOptions& options, std::string* error);
  ~Station();  ///< stop()
  /// Ordered shutdown: stop accepting, close WebSockets (1001), end the active run as aborted,
  /// flush and close the database. Idempotent.
  void stop();
  unsigned short port() const;
  const std::string& token() const;
  const std::string& token_file() const;  ///< "" when the token came from the option/env
  std::string base_url() const;           ///< "http://HOST:PORT"
  unsigned short mavlink_port() const;    ///< bound UDP port of the MAVLink source, 0 = off
  unsigned short json_port() const;
  unsigned short foxglove_port() const;  ///< bound port of the Foxglove endpoint, 0 = off ///<
                                         ///< bound UDP port of the JSON source, 0 = off

  struct Impl;

 private:
  explicit Station(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// Runs until SIGINT/SIGTERM; returns the exit code (0 after a clean shutdown).
int run_serve(const ServeOptions& options);

}  // namespace agv
