// libFuzzer target: arbitrary query strings on GET /api/v1/runs/{id}/telemetry of a stored run
// (a three-second paper mission recorded once, at start), through Api::handle: the filters
// (vehicle_id, from, to, max_rate_hz), the format (csv, json, ...), percent-decoding, repeated
// keys. Checked: a status, problem+json on every error, never a 500, a streamed body read to its
// end.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>

#include "fuzz/fuzz_api_env.hpp"

namespace {

// Dispatches the short mission and waits (at most 120 s) until its run is stored as finished.
std::string record_a_run(const agv::fuzz::FuzzApi& env) {
  const std::string body = R"({"mission": {"scenario": "paper", "leader": "agv1",
    "followers": ["agv2", "agv3"], "formation": {"shape": "triangle", "spacing_m": 1.5},
    "waypoints": [[4, 0], [12, 2]], "speed_mps": 0.6, "params": {"sim": {"duration_s": 3}}}})";
  const agv::ApiResponse r = env.call("POST", "/api/v1/runs", body);
  const nlohmann::json j = nlohmann::json::parse(r.body, nullptr, false);
  if (!j.is_object() || !j.contains("id")) {
    std::fprintf(stderr, "cannot dispatch the fuzz run: %d %s\n", r.status, r.body.c_str());
    std::abort();
  }
  const std::string id = j["id"].get<std::string>();
  for (int i = 0; i < 1200; ++i) {
    const nlohmann::json run =
        nlohmann::json::parse(env.call("GET", "/api/v1/runs/" + id).body, nullptr, false);
    const std::string status = run.value("status", "");
    if (status != "running" && status != "pending" && status != "paused" && !status.empty())
      return id;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::fprintf(stderr, "the fuzz run never finished\n");
  std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static agv::fuzz::FuzzApi env;
  static const std::string run_id = record_a_run(env);
  const std::string query(reinterpret_cast<const char*>(data), size);
  agv::ApiResponse r = env.call("GET", "/api/v1/runs/" + run_id + "/telemetry?" + query);
  agv::fuzz::check_response(r);
  return 0;
}
