#pragma once
// The two UDP vehicle sources of the ground station. Each owns one socket, one I/O thread and
// its own io_context (nothing on the HTTP side can stall it, and it cannot stall the
// simulator): datagrams in → parse → Fleet (poses, endpoints, counters); Fleet commands out →
// datagrams to the learned endpoints. Asio stays inside the .cpp files.
// This header holds what both have in common; each source has its own header beside its codec.
#include <string>

namespace agv {

struct UdpSourceOptions {
  std::string bind;               ///< HOST:PORT to bind (port 0 = any free port)
  double rate_limit_hz = 1000.0;  ///< sustained datagrams/s admitted per remote endpoint
  double rate_burst = 200.0;      ///< datagrams admitted at once per remote endpoint
};

}  // namespace agv
