#pragma once
// The live Foxglove endpoint (`serve --foxglove HOST:PORT`, off by default): a WebSocket server
// on its own port speaking foxglove.websocket.v1 (the protocol logic is server/foxglove/live.hpp;
// this is its transport). One io_context on one thread; every handler runs on it, so sessions
// need no strand. A snapshot poll (pump_hz) fans the latest messages out; a slow client loses
// messages (a newer one replaces an unsent older one of the same channel; events wait in a
// bounded queue), counted, and never holds up the simulation or the other clients.
#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

namespace agv {

class RunManager;
class RunStore;

struct FoxgloveServerOptions {
  std::string host = "127.0.0.1";
  unsigned short port = 8765;  ///< Foxglove's default; 0 = any free port
  std::string name = "agv-station";
  std::string session_id;          ///< serverInfo.sessionId: the station's session
  double pump_hz = 20.0;           ///< snapshots fanned out per second (the control rate)
  double grid_hz = 1.0;            ///< occupancy grid messages per second at most
  std::size_t event_queue = 1024;  ///< per client: /events messages waiting; older ones dropped
  std::size_t text_queue = 256;    ///< per client: advertise/status frames; more = too slow, closed
};

struct FoxgloveServerStats {
  std::uint64_t connections = 0;  ///< accepted WebSocket sessions so far
  std::uint64_t open = 0;         ///< open now
  std::uint64_t refused = 0;      ///< upgrade requests without the foxglove.websocket.v1 protocol
  std::uint64_t messages_sent = 0;
  std::uint64_t messages_dropped = 0;  ///< replaced unsent, or pushed out of the event queue
  std::uint64_t bad_messages = 0;      ///< client messages answered with an error status
};

/// The counters as GET /health shows them (member "foxglove").
nlohmann::json stats_json(const FoxgloveServerStats& s);

class FoxgloveServer {
 public:
  FoxgloveServer(FoxgloveServerOptions options, RunManager& runs, RunStore& store);
  ~FoxgloveServer();  ///< shutdown()
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  bool start(std::string* error);  ///< binds and starts the I/O thread
  unsigned short port() const;
  void shutdown();  ///< closes every session (1001) and joins the thread; idempotent
  FoxgloveServerStats stats() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
