#pragma once
// The Beast and Asio headers of the network edge and the short names its code uses (beast, http,
// websocket, net, tcp). Included only by the Beast translation units of server/http/
// (http_server.cpp, ws_session.cpp, foxglove_server.cpp) and by the tests that talk to them: each
// such unit costs tens of seconds to compile, so keep their number small.
#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <string>

namespace agv {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

/// Opens `acceptor` on host:port (reusing the address, the longest backlog). False, with *error
/// ("bad address …" or "cannot listen on host:port: …"), when it cannot.
inline bool listen_on(tcp::acceptor& acceptor, const std::string& host, unsigned short port,
                      std::string* error) {
  beast::error_code ec;
  const auto addr = net::ip::make_address(host, ec);
  if (ec) {
    if (error) *error = "bad address " + host + ": " + ec.message();
    return false;
  }
  const tcp::endpoint ep(addr, port);
  acceptor.open(ep.protocol(), ec);
  if (!ec) acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor.bind(ep, ec);
  if (!ec) acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec && error)
    *error = "cannot listen on " + host + ":" + std::to_string(port) + ": " + ec.message();
  return !ec;
}

}  // namespace agv
