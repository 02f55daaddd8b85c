#pragma once
// JSON-over-UDP vehicles and motion-capture bridges, on one UDP socket; see docs/udp-protocol.md.
// One socket, one I/O thread and its own io_context; Asio stays inside the .cpp file.
#include <cstdint>
#include <memory>
#include <string>

#include "server/link/fleet.hpp"
#include "server/link/udp_source.hpp"

namespace agv {

struct JsonSourceOptions : UdpSourceOptions {
  JsonSourceOptions() { bind = "127.0.0.1:14560"; }
};

/// What a JsonSource saw and sent (for diagnostics and tests; the Fleet counts per endpoint).
struct JsonSourceStats {
  std::uint64_t datagrams = 0;  ///< received, before the rate limit
  std::uint64_t malformed = 0;  ///< parse errors and packets the station does not take
  std::uint64_t rate_limited = 0;
  std::uint64_t duplicates = 0;    ///< dropped by the sequence tracker
  std::uint64_t reordered = 0;     ///< dropped by the sequence tracker (older than the newest)
  std::uint64_t lost = 0;          ///< gaps in senders' seq (net of late arrivals)
  std::uint64_t restarts = 0;      ///< senders that came back with a new session
  std::uint64_t poses = 0;         ///< bodies delivered to Fleet::update_pose
  std::uint64_t unregistered = 0;  ///< bodies / heartbeats of no registered vehicle
  std::uint64_t sent = 0;          ///< datagrams sent (cmd_vel, state, mission)
  std::uint64_t no_endpoint = 0;   ///< commands dropped: the vehicle's endpoint is not known yet
  std::uint64_t send_errors = 0;   ///< encode or send_to failures
};

class JsonSource {
 public:
  static std::unique_ptr<JsonSource> start(const JsonSourceOptions& options, Fleet& fleet,
                                           std::string* error);
  ~JsonSource();
  void stop();
  unsigned short port() const;
  JsonSourceStats stats() const;
  struct Impl;

 private:
  explicit JsonSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace agv
