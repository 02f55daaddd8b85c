// End to end over real sockets on 127.0.0.1: the in-process Station (port 0, temporary database)
// driven by a Beast HTTP and WebSocket client, and the agv-station binary as a subprocess for
// SIGTERM and kill -9. Every wait is bounded (socket timeouts, polling deadlines).
// GCC 12 with -fsanitize=address,undefined -O2 reports -Wmaybe-uninitialized inside Beast's
// response parser (boost::optional<std::uint64_t> content length, inlined here, so the system
// header exemption does not apply): a known false positive; silenced for this file only.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <optional>
#include <thread>

#include "control/geometry.hpp"
#include "server/cli/serve_command.hpp"
#include "server/http/beast.hpp"
#include "server/http/http_server.hpp"
#include "server/store/token_store.hpp"
#include "tests/server/http/station_env.hpp"
#include "tests/server/server_test_env.hpp"

namespace agv {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;

using test::kTok;
using test::StationEnv;

struct HttpClient {
  net::io_context ioc;
  beast::tcp_stream stream{ioc};
  beast::flat_buffer buffer;
  unsigned short port;

  explicit HttpClient(unsigned short p) : port(p) {
    stream.expires_after(10s);
    stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  }

  http::response<http::string_body> request(
      http::verb verb, const std::string& target, const std::string& body = "", bool auth = false,
      const std::vector<std::pair<std::string, std::string>>& headers = {}) {
    http::request<http::string_body> req{verb, target, 11};
    req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
    if (auth) req.set(http::field::authorization, std::string("Bearer ") + kTok);
    for (const auto& [k, v] : headers) req.set(k, v);
    if (!body.empty()) {
      req.set(http::field::content_type, "application/json");
      req.body() = body;
    }
    req.prepare_payload();
    stream.expires_after(10s);
    http::write(stream, req);
    http::response_parser<http::string_body> parser;
    parser.body_limit(256 * 1024 * 1024);
    http::read(stream, buffer, parser);
    return parser.release();
  }
  http::response<http::string_body> get(const std::string& target) {
    return request(http::verb::get, target);
  }
};

struct WsClient {
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
  beast::flat_buffer buffer;

  explicit WsClient(unsigned short port, const std::string& origin = "") {
    beast::get_lowest_layer(ws).expires_after(5s);
    beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws.set_option(websocket::stream_base::decorator([origin](websocket::request_type& r) {
      if (!origin.empty()) r.set(http::field::origin, origin);
    }));
    const std::string host = "127.0.0.1:" + std::to_string(port);
    ws.handshake(host, "/api/v1/stream");
    beast::get_lowest_layer(ws).expires_never();
    websocket::stream_base::timeout t{};
    t.handshake_timeout = 5s;
    t.idle_timeout = 10s;  // bounds every read below
    t.keep_alive_pings = false;
    ws.set_option(t);
  }
  json read() {
    buffer.consume(buffer.size());
    ws.read(buffer);
    return json::parse(beast::buffers_to_string(buffer.data()));
  }
  void send(const std::string& text) {
    ws.text(true);
    ws.write(net::buffer(text));
  }
  /// Reads until a message satisfies pred (at most n messages).
  template <class P>
  json read_until(P pred, int n = 500) {
    for (int i = 0; i < n; ++i) {
      json m = read();
      if (pred(m)) return m;
    }
    ADD_FAILURE() << "no matching message in " << n;
    return {};
  }
};

json wait_run(HttpClient& c, const std::string& id, const std::string& want,
              std::chrono::seconds timeout = 60s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  json r;
  while (std::chrono::steady_clock::now() < end) {
    r = json::parse(c.get("/api/v1/runs/" + id).body());
    if (r["status"] == want) return r;
    std::this_thread::sleep_for(20ms);
  }
  ADD_FAILURE() << "run " << id << " never became " << want << ": " << r.dump();
  return r;
}

std::string mission_body() { return json{{"mission", test::smallest_mission()}}.dump(); }

// The stream's auth message takes named tokens too: auth_ok names the holder and role; a viewer's
// cancel is refused as forbidden, an operator's reaches the run manager (here: no such active
// run), a revoked token is unauthorized. Over REST, the same tokens get 403 and 401.
TEST(HttpE2E, StreamCommandsAndRestNeedTheOperatorRole) {
  StationEnv env(0.0);
  std::string err;
  auto store = RunStore::open((env.dir / "station.db").string(), &err);
  ASSERT_TRUE(store) << err;
  auto tokens = TokenStore::open(*store);
  ASSERT_TRUE(tokens);
  const std::string viewer = (*tokens)->add("vera", Role::viewer).value().token;
  const std::string oper = (*tokens)->add("otto", Role::operator_).value().token;
  const std::string gone = (*tokens)->add("rex", Role::admin).value().token;
  ASSERT_TRUE((*tokens)->revoke("rex"));
  auto session = [&](const std::string& token) {
    auto ws = std::make_unique<WsClient>(env.port());
    EXPECT_EQ(ws->read()["type"], "hello");
    ws->send(json{{"type", "auth"}, {"token", token}}.dump());
    return ws;
  };
  auto as_viewer = session(viewer);
  const json ok = as_viewer->read();
  EXPECT_EQ(ok["type"], "auth_ok");
  EXPECT_EQ(ok["name"], "vera");
  EXPECT_EQ(ok["role"], "viewer");
  as_viewer->send(R"({"type":"cancel","run_id":"r-x"})");
  json e = as_viewer->read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "forbidden");
  EXPECT_NE(e["detail"].get<std::string>().find("needs the role operator"), std::string::npos);
  auto as_operator = session(oper);
  EXPECT_EQ(as_operator->read()["role"], "operator");
  as_operator->send(R"({"type":"cancel","run_id":"r-x"})");
  e = as_operator->read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "conflict") << "past the role check: r-x is simply not active";
  auto revoked = session(gone);
  EXPECT_EQ(revoked->read()["code"], "unauthorized");

  HttpClient c(env.port());
  auto stop_as = [&](const std::string& token) {
    return c.request(http::verb::post, "/api/v1/stop", "", false,
                     {{"Authorization", "Bearer " + token}});
  };
  EXPECT_EQ(stop_as(viewer).result_int(), 403);
  EXPECT_EQ(stop_as(gone).result_int(), 401);
  EXPECT_EQ(stop_as(oper).result_int(), 202);
}

// /health shows the Foxglove server's counters when it runs, and nothing of it when it is off.
TEST(HttpE2E, HealthShowsTheFoxgloveServerWhenItRuns) {
  StationEnv off(0.0);
  ASSERT_TRUE(off.station);
  EXPECT_FALSE(
      json::parse(HttpClient(off.port()).get("/api/v1/health").body()).contains("foxglove"));
  StationEnv on(0.0, "127.0.0.1:0");
  ASSERT_TRUE(on.station);
  const json h = json::parse(HttpClient(on.port()).get("/api/v1/health").body());
  ASSERT_TRUE(h.contains("foxglove")) << h.dump();
  EXPECT_EQ(h["foxglove"]["open"], 0);
  EXPECT_EQ(h["foxglove"]["connections"], 0);
  EXPECT_TRUE(h["foxglove"].contains("messages_dropped"));
}

TEST(HttpE2E, DispatchCompleteTelemetryEventsRerunOverRealSockets) {
  StationEnv env(0.0);
  ASSERT_TRUE(env.station);
  ASSERT_GT(env.port(), 0);
  HttpClient c(env.port());  // one keep-alive connection for everything below
  auto h = c.get("/api/v1/health");
  ASSERT_EQ(h.result_int(), 200);
  EXPECT_EQ(json::parse(h.body())["status"], "ok");
  EXPECT_EQ(json::parse(c.get("/api/v1/vehicles").body())["vehicles"].size(), 3U);

  EXPECT_EQ(c.request(http::verb::post, "/api/v1/runs", mission_body()).result_int(), 401);
  auto d = c.request(http::verb::post, "/api/v1/runs", mission_body(), true);
  ASSERT_EQ(d.result_int(), 202) << d.body();
  const std::string id = json::parse(d.body())["id"];
  EXPECT_EQ(std::string(d[http::field::location]), "/api/v1/runs/" + id);
  const json run = wait_run(c, id, "succeeded");
  EXPECT_EQ(run["summary"]["goal_reached"], true);
  const std::uint64_t steps = run["summary"]["steps"];

  auto csv = c.get("/api/v1/runs/" + id + "/telemetry?format=csv");
  ASSERT_EQ(csv.result_int(), 200);
  EXPECT_TRUE(csv.chunked());
  EXPECT_EQ(std::string(csv[http::field::content_type]), "text/csv; charset=utf-8");
  const std::string& body = csv.body();
  EXPECT_EQ(body.rfind("t_s,id,role,x_m,", 0), 0U);
  EXPECT_EQ(std::count(body.begin(), body.end(), '\n'), static_cast<long>(1 + 3 * (steps + 1)));
  auto tj = c.get("/api/v1/runs/" + id + "/telemetry?vehicle_id=agv1&max_rate_hz=1");
  ASSERT_EQ(tj.result_int(), 200);
  EXPECT_GE(json::parse(tj.body())["samples"].size(), 10U);

  auto ev = c.get("/api/v1/runs/" + id + "/events?page_size=500");
  ASSERT_EQ(ev.result_int(), 200);
  const json events = json::parse(ev.body())["events"];
  ASSERT_GE(events.size(), 3U);
  EXPECT_EQ(events.back()["detail"], "succeeded");

  auto re = c.request(http::verb::post, "/api/v1/runs", json{{"rerun_of", id}}.dump(), true);
  ASSERT_EQ(re.result_int(), 202);
  const json again = wait_run(c, json::parse(re.body())["id"], "succeeded");
  EXPECT_EQ(again["state_hash"], run["state_hash"]);

  auto g = c.get("/api/v1/maps/occupancy");
  ASSERT_EQ(g.result_int(), 200);
  const std::string etag(g[http::field::etag]);
  EXPECT_EQ(
      c.request(http::verb::get, "/api/v1/maps/occupancy", "", false, {{"If-None-Match", etag}})
          .result_int(),
      304);
  EXPECT_EQ(json::parse(c.get("/api/v1/openapi.json").body())["openapi"], "3.1.0");

  // Static files: the web root, MIME types, hostile targets.
  auto idx = c.get("/");
  EXPECT_EQ(idx.result_int(), 200);
  EXPECT_EQ(std::string(idx[http::field::content_type]), "text/html; charset=utf-8");
  EXPECT_EQ(std::string(c.get("/app.js")[http::field::content_type]),
            "text/javascript; charset=utf-8");
  EXPECT_EQ(c.get("/../secret.txt").result_int(), 403);
  EXPECT_EQ(c.get("/%2e%2e/secret.txt").result_int(), 403);
  EXPECT_EQ(c.get("/nope.css").result_int(), 404);
  EXPECT_EQ(c.request(http::verb::post, "/app.js").result_int(), 405);

  // Body over 1 MiB: 413 (the server then closes the connection).
  HttpClient big(env.port());
  auto r413 =
      big.request(http::verb::put, "/api/v1/scenarios/x", std::string(1024 * 1024 + 10, ' '), true);
  EXPECT_EQ(r413.result_int(), 413);
}

TEST(HttpE2E, WebSocketHelloSnapshotUpdatesErrorsAndGoingAway) {
  StationEnv env(1.0);  // real time, so that updates keep coming while we read
  ASSERT_TRUE(env.station);
  WsClient ws(env.port());
  const json hello = ws.read();
  EXPECT_EQ(hello["type"], "hello");
  EXPECT_EQ(hello["seq"], 1);
  EXPECT_EQ(hello["session_id"].get<std::string>().size(), 16U);
  EXPECT_TRUE(hello["server_time"].is_string());
  EXPECT_EQ(hello["capabilities"]["topics"].size(), 5U);

  ws.send(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":20})");
  json m = ws.read();
  EXPECT_EQ(m["type"], "subscribed");
  json snap = ws.read();
  EXPECT_EQ(snap["type"], "snapshot");
  EXPECT_EQ(snap["topic"], "vehicles");
  EXPECT_EQ(snap["data"]["vehicles"].size(), 3U);
  std::int64_t last_seq = snap["seq"];

  HttpClient c(env.port());
  auto d = c.request(http::verb::post, "/api/v1/runs", mission_body(), true);
  ASSERT_EQ(d.result_int(), 202);
  const std::string id = json::parse(d.body())["id"];
  // Updates of the running mission: seq strictly increasing, simulation time advancing.
  double last_t = -1.0;
  int updates = 0;
  for (int i = 0; i < 200 && updates < 5; ++i) {
    json u = ws.read();
    EXPECT_GT(u["seq"].get<std::int64_t>(), last_seq);
    last_seq = u["seq"];
    if (u["type"] != "update" || u["data"]["run_id"] != id) continue;
    EXPECT_GT(u["data"]["sim_time_s"].get<double>(), last_t);
    last_t = u["data"]["sim_time_s"];
    ++updates;
    // Every vehicle carries its VFH+ angles and the repulsion (the dashboard's live plots).
    for (const json& v : u["data"]["vehicles"]) {
      EXPECT_TRUE(v["vfh"]["target_rad"].is_number()) << v.dump();
      EXPECT_TRUE(v["repulsion"]["magnitude"].get<double>() >= 0.0) << v.dump();
    }
  }
  EXPECT_EQ(updates, 5);

  // The vfh topic carries the vehicle's lidar scan at its beam angles: paper.json has 360 beams
  // over [-pi, pi) (step 2 pi / 360) and a 4 m range; a return is whole cm in [5, 400] (range_min
  // 0.05 m), no return is null. (At the start nothing is within 4 m of agv1: the followers start
  // 7 m away, o1 is at x = 8 m; the browser test checks beams with returns later in the run.)
  ws.send(R"({"type":"subscribe","topic":"vfh","vehicle_id":"agv1","max_rate_hz":20})");
  json scan = ws.read_until([](const json& x) {
    return x["topic"] == "vfh" && x["type"] == "update" &&
           x["data"]["scan"]["ranges_cm"].size() == 360U;
  })["data"]["scan"];
  EXPECT_DOUBLE_EQ(scan["angle_min_rad"].get<double>(), -kPi);
  EXPECT_DOUBLE_EQ(scan["angle_step_rad"].get<double>(), 2.0 * kPi / 360.0);
  EXPECT_DOUBLE_EQ(scan["range_max_m"].get<double>(), 4.0);
  for (const json& r : scan["ranges_cm"]) {
    if (r.is_null()) continue;
    ASSERT_TRUE(r.is_number_integer()) << r;
    EXPECT_GE(r.get<int>(), 5);
    EXPECT_LE(r.get<int>(), 400);
  }
  ws.send(R"({"type":"unsubscribe","topic":"vfh"})");

  // Malformed frames are answered with an error, never a crash; the connection stays usable.
  ws.send("this is not json");
  json e = ws.read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "bad_message");
  ws.ws.binary(true);
  ws.ws.write(net::buffer(std::string("\x01\x02", 2)));
  e = ws.read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "bad_message");
  ws.send(R"({"type":"auth","token":"late"})");
  e = ws.read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "auth_not_first");
  ws.send(R"({"type":"cancel","run_id":"x"})");
  e = ws.read_until([](const json& x) { return x["type"] == "error"; });
  EXPECT_EQ(e["code"], "unauthorized");

  // Events: a snapshot of the run so far, then the events as they happen (cancel via an
  // authenticated second connection).
  WsClient cmd(env.port());
  EXPECT_EQ(cmd.read()["type"], "hello");
  cmd.send(std::string(R"({"type":"auth","token":")") + kTok + "\"}");
  EXPECT_EQ(cmd.read()["type"], "auth_ok");
  cmd.send(R"({"type":"subscribe","topic":"events"})");
  EXPECT_EQ(cmd.read()["type"], "subscribed");
  json es = cmd.read();
  EXPECT_EQ(es["type"], "snapshot");
  EXPECT_EQ(es["data"]["run_id"], id);
  cmd.send(R"({"type":"cancel","run_id":")" + id + "\"}");
  EXPECT_EQ(cmd.read_until([](const json& x) { return x["type"] == "ack"; })["run_id"], id);
  json canceled = cmd.read_until([](const json& x) {
    return x["type"] == "event" && x["data"]["kind"] == "state_change" &&
           x["data"]["detail"] == "canceled";
  });
  EXPECT_EQ(canceled["data"]["run_id"], id);

  // A foreign Origin is refused at the upgrade; the server's own is accepted.
  EXPECT_THROW(WsClient(env.port(), "http://evil.example"), beast::system_error);
  WsClient same(env.port(), "http://127.0.0.1:" + std::to_string(env.port()));
  EXPECT_EQ(same.read()["type"], "hello");

  // Shutdown closes the stream with 1001 (going away).
  env.station->stop();
  beast::error_code ec;
  for (int i = 0; i < 1000 && !ec; ++i) ws.ws.read(ws.buffer, ec);
  // This thread was inside stop() and could not answer the close handshake, so the server's
  // backstop dropped the TCP connection: the read ends in closed or not-connected, but the close
  // frame with 1001 arrived first.
  EXPECT_TRUE(ec);
  EXPECT_EQ(ws.ws.reason().code, websocket::close_code::going_away);
}

// Two runs on disjoint vehicles at once, over real sockets: the stream shows both worlds, each
// vehicle with its run; a third run on a held vehicle is 409; both end on their own.
TEST(HttpE2E, TwoConcurrentRunsAreBothStreamed) {
  StationEnv env(1.0);
  ASSERT_TRUE(env.station);
  HttpClient c(env.port());
  const json b = test::renamed_scenario("paper", "b");
  ASSERT_EQ(c.request(http::verb::put, "/api/v1/scenarios/paper_b", b.dump(), true).result_int(),
            201);
  WsClient ws(env.port());
  ws.read();  // hello
  ws.send(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":20})");
  auto r1 = c.request(http::verb::post, "/api/v1/runs", mission_body(), true);
  auto r2 = c.request(http::verb::post, "/api/v1/runs",
                      json{{"mission", {{"scenario", "paper_b"}}}}.dump(), true);
  ASSERT_EQ(r1.result_int(), 202) << r1.body();
  ASSERT_EQ(r2.result_int(), 202) << r2.body();
  const std::string id1 = json::parse(r1.body())["id"], id2 = json::parse(r2.body())["id"];
  auto r3 = c.request(http::verb::post, "/api/v1/runs", mission_body(), true);
  EXPECT_EQ(r3.result_int(), 409) << r3.body();
  const json u = ws.read_until([&](const json& m) {
    return m.value("topic", "") == "vehicles" && m.contains("data") && m["data"].is_object() &&
           m["data"].contains("runs") && m["data"]["runs"].size() == 2;
  });
  ASSERT_EQ(u["data"]["runs"].size(), 2U) << u.dump();
  EXPECT_EQ(u["data"]["runs"][0]["run_id"], id1);
  EXPECT_EQ(u["data"]["runs"][1]["run_id"], id2);
  EXPECT_EQ(u["data"]["run_id"], id2);
  ASSERT_EQ(u["data"]["vehicles"].size(), 6U);
  for (const json& v : u["data"]["vehicles"])
    EXPECT_EQ(v["run_id"], v["id"].get<std::string>()[0] == 'b' ? id2 : id1) << v.dump();
  // The grid topic of the older run, by its id; an id that is not active is not_found.
  ws.send(R"({"type":"subscribe","topic":"grid","run_id":"r-nope"})");
  const json nf = ws.read_until([](const json& m) { return m.value("type", "") == "error"; });
  EXPECT_EQ(nf["code"], "not_found") << nf.dump();
  ws.send(
      json{{"type", "subscribe"}, {"topic", "grid"}, {"run_id", id1}, {"max_rate_hz", 5}}.dump());
  const json g = ws.read_until([](const json& m) {
    return m.value("type", "") == "snapshot" && m.value("topic", "") == "grid";
  });
  EXPECT_EQ(g["data"]["run_id"], id1) << g.dump().substr(0, 300);
  for (const std::string& id : {id1, id2})
    EXPECT_EQ(
        c.request(http::verb::post, "/api/v1/runs/" + id + "/cancellation", "", true).result_int(),
        202);
  wait_run(c, id1, "canceled", 10s);
  wait_run(c, id2, "canceled", 10s);
}

TEST(HttpE2E, TwentyConcurrentWebSocketClientsAllReceiveUpdates) {
  StationEnv env(1.0);
  ASSERT_TRUE(env.station);
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < 20; ++i) {
    clients.push_back(std::make_unique<WsClient>(env.port()));
    EXPECT_EQ(clients.back()->read()["type"], "hello");
    clients.back()->send(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":10})");
  }
  HttpClient c(env.port());
  ASSERT_EQ(c.request(http::verb::post, "/api/v1/runs", mission_body(), true).result_int(), 202);
  for (auto& cl : clients) {
    int updates = 0;
    for (int i = 0; i < 100 && updates < 3; ++i) updates += cl->read()["type"] == "update" ? 1 : 0;
    EXPECT_EQ(updates, 3);
  }
}

// The binary as a subprocess: prints "listening on http://127.0.0.1:PORT" on stdout.
struct Child {
  pid_t pid = -1;
  unsigned short port = 0;
  Child(const std::filesystem::path& dir, const std::string& speed) {
    int fds[2];
    EXPECT_EQ(pipe(fds), 0);
    pid = fork();
    if (pid == 0) {
      dup2(fds[1], STDOUT_FILENO);
      close(fds[0]);
      const std::string db = (dir / "child.db").string();
      const std::string web = dir.string();
      execl(AGV_BINARY, AGV_BINARY, "serve", "--http", "127.0.0.1:0", "--db", db.c_str(), "--web",
            web.c_str(), "--token", kTok, "--speed", speed.c_str(), "--mavlink-udp", "127.0.0.1:0",
            "--json-udp", "127.0.0.1:0", static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    FILE* out = fdopen(fds[0], "r");
    char line[256];
    const std::string prefix = "listening on http://127.0.0.1:";
    // fgets blocks at most until the child prints or dies (then EOF).
    while (fgets(line, sizeof line, out) != nullptr) {
      const std::string l(line);
      if (l.rfind(prefix, 0) == 0) {
        port = static_cast<unsigned short>(std::stoi(l.substr(prefix.size())));
        break;
      }
    }
    fclose(out);
  }
  /// Exit status after a signal, waiting at most `limit`; -1 if still running.
  int wait_exit(std::chrono::milliseconds limit, std::chrono::milliseconds* took) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < limit) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        *took = std::chrono::duration_cast<std::chrono::milliseconds>(
            std::chrono::steady_clock::now() - t0);
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(5ms);
    }
    return -1;
  }
  ~Child() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

std::string start_run_and_wait_running(unsigned short port) {
  HttpClient c(port);
  auto d = c.request(http::verb::post, "/api/v1/runs", mission_body(), true);
  EXPECT_EQ(d.result_int(), 202);
  const std::string id = json::parse(d.body())["id"];
  wait_run(c, id, "running", 10s);
  return id;
}

/// `agv-station serve` as a child process on a database in a temporary directory of its own.
class ServeProcess : public ::testing::Test {
 protected:
  void TearDown() override {
    child.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
  /// Starts the child (speed 1) and a run on it, and waits until the run is running.
  void start_child_with_a_running_run() {
    child.emplace(dir, "1");
    ASSERT_GT(child->port, 0);
    id = start_run_and_wait_running(child->port);
  }

  const std::filesystem::path dir =
      test::make_temp_dir(::testing::UnitTest::GetInstance()->current_test_info()->name());
  std::optional<Child> child;
  std::string id;  ///< the run started on the child
};

TEST_F(ServeProcess, SigtermAbortsTheRunAndExitsZeroWithinTwoSeconds) {
  ASSERT_NO_FATAL_FAILURE(start_child_with_a_running_run());
  {
    WsClient ws(child->port);
    EXPECT_EQ(ws.read()["type"], "hello");
    std::this_thread::sleep_for(300ms);  // some samples on disk
    ASSERT_EQ(kill(child->pid, SIGTERM), 0);
    std::chrono::milliseconds took{0};
    const int code = child->wait_exit(3000ms, &took);
    EXPECT_EQ(code, 0);
    EXPECT_LT(took.count(), 2000);
    beast::error_code ec;
    for (int i = 0; i < 1000 && !ec; ++i) ws.ws.read(ws.buffer, ec);
    EXPECT_EQ(ws.ws.reason().code, websocket::close_code::going_away);
  }
  child.reset();
  std::string err;
  auto store = RunStore::open((dir / "child.db").string(), &err);
  ASSERT_TRUE(store) << err;
  auto run = store->get_run(id);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, RunStatus::aborted);
  EXPECT_GT(store->count_samples(id), 0);
}

TEST_F(ServeProcess, KillNineDuringARunIsRecoveredAsAbortedOnNextStart) {
  ASSERT_NO_FATAL_FAILURE(start_child_with_a_running_run());
  std::this_thread::sleep_for(1500ms);  // > 1 s of samples, committed by the 250 ms batches
  ASSERT_EQ(kill(child->pid, SIGKILL), 0);
  std::chrono::milliseconds took{0};
  EXPECT_EQ(child->wait_exit(3000ms, &took), 128 + SIGKILL);
  child.reset();
  // The next start marks the run aborted and keeps the samples older than 1 s before the kill:
  // at 20 Hz, 1.5 s of real time at speed 1 is ~30 ticks × 3 vehicles; at least the first 0.5 s
  // (10 ticks, 30 rows) must be there.
  Child again(dir, "1");
  ASSERT_GT(again.port, 0);
  HttpClient c(again.port);
  const json run = json::parse(c.get("/api/v1/runs/" + id).body());
  EXPECT_EQ(run["status"], "aborted");
  const std::string csv = c.get("/api/v1/runs/" + id + "/telemetry?format=csv").body();
  EXPECT_GE(std::count(csv.begin(), csv.end(), '\n'), 1 + 30);
  kill(again.pid, SIGTERM);
  EXPECT_EQ(again.wait_exit(3000ms, &took), 0);
}

}  // namespace
}  // namespace agv

namespace agv {
namespace {

// A client that never reads (tiny socket buffers on both ends, so the server's write to it stalls
// at once) loses telemetry frames and is closed when its event queue fills, while a normal client
// on the same server keeps receiving every update at its rate.
TEST(HttpE2E, SlowWebSocketClientDoesNotDisturbANormalOne) {
  test::ApiEnv env(4.0);  // 4 × real time: the mission's events arrive within a few seconds
  HttpServerOptions o;
  o.host = "127.0.0.1";
  o.port = 0;
  o.session_id = "slowtest";
  o.ws_event_queue = 4;
  o.ws_send_buffer_bytes = 4096;
  HttpServer server(o, *env.api, *env.runs);
  std::string err;
  ASSERT_TRUE(server.start(&err)) << err;

  net::io_context slow_ioc;
  websocket::stream<tcp::socket> slow(slow_ioc);
  slow.next_layer().open(tcp::v4());
  slow.next_layer().set_option(net::socket_base::receive_buffer_size(1024));
  slow.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server.port()));
  slow.handshake("127.0.0.1", "/api/v1/stream");
  for (const char* t : {R"({"type":"subscribe","topic":"grid","max_rate_hz":50})",
                        R"({"type":"subscribe","topic":"vehicles","max_rate_hz":50})",
                        R"({"type":"subscribe","topic":"events"})"})
    slow.write(net::buffer(std::string(t)));

  WsClient normal(server.port());
  EXPECT_EQ(normal.read()["type"], "hello");
  normal.send(R"({"type":"subscribe","topic":"vehicles","max_rate_hz":20})");
  ASSERT_EQ(
      env.call("POST", "/api/v1/runs", json{{"mission", test::smallest_mission()}}.dump()).status,
      202);

  // The normal client: 40 updates at ≤ 20 Hz take ≥ 2 s of wall time, with increasing seq.
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t last_seq = 0;
  int updates = 0;
  for (int i = 0; i < 400 && updates < 40; ++i) {
    json m = normal.read();
    EXPECT_GT(m["seq"].get<std::int64_t>(), last_seq);
    last_seq = m["seq"];
    updates += m["type"] == "update" ? 1 : 0;
  }
  EXPECT_EQ(updates, 40);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 6s);  // 40 at 20 Hz ≈ 2 s: not held up
  // The slow one lost telemetry, and was closed once more events waited than its queue holds.
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (server.stats().slow_clients_closed == 0 && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(20ms);
  const HttpServerStats st = server.stats();
  EXPECT_GT(st.telemetry_dropped, 0U);
  EXPECT_EQ(st.slow_clients_closed, 1U);
  EXPECT_EQ(normal.read()["seq"].get<std::int64_t>(),
            last_seq + 1);  // the normal one is still open
  server.shutdown();
}

}  // namespace
}  // namespace agv
