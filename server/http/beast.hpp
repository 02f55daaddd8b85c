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

namespace agv {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

}  // namespace agv
