#pragma once
// The REST API of a station with nothing around it, for the fuzz targets that drive Api::handle:
// a database in a fresh temporary directory (removed at exit), its sample writer, a run manager
// on sim/scenarios (at full speed, one run at a time) and the router holding kFuzzToken. No
// sockets, no vehicles; built once per fuzzer process.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <string>

#include "server/api/api.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::fuzz {

inline constexpr const char* kFuzzToken = "fuzz-token";

struct FuzzApi {
  std::filesystem::path dir;
  std::unique_ptr<RunStore> store;
  std::unique_ptr<SampleWriter> writer;
  std::unique_ptr<RunManager> runs;
  std::unique_ptr<Api> api;

  FuzzApi() {
    dir = std::filesystem::temp_directory_path() /
          ("agv-fuzz-" + std::to_string(::getpid()) + "-" + std::to_string(std::random_device{}()));
    std::filesystem::create_directories(dir);
    std::string err;
    const std::string db = (dir / "fuzz.db").string();
    store = RunStore::open(db, &err);
    if (store) writer = SampleWriter::start(db, &err);
    RunManagerOptions ro;
    ro.default_scenario_path = std::string(AGV_SCENARIO_DIR) + "/paper.json";
    ro.scenario_dir = AGV_SCENARIO_DIR;
    ro.speed = 0.0;
    if (writer) runs = RunManager::create(ro, *store, *writer, &err);
    if (!runs) {
      std::fprintf(stderr, "fuzz station: %s\n", err.c_str());
      std::abort();
    }
    ApiOptions ao;
    ao.token = kFuzzToken;
    ao.session_id = "s-fuzz";
    api = std::make_unique<Api>(*runs, *store, ao);
  }
  ~FuzzApi() {
    api.reset();
    runs->stop();
    runs.reset();
    writer->stop();
    writer.reset();
    store.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }

  ApiResponse call(const std::string& method, const std::string& target, std::string body = "",
                   bool auth = true) const {
    ApiRequest r;
    r.method = method;
    r.target = target;
    r.body = std::move(body);
    if (auth) r.headers["authorization"] = std::string("Bearer ") + kFuzzToken;
    return api->handle(r);
  }
};

/// Every answer of the API is a status of 200..599 and, when it is an error, problem+json; a
/// streamed body is read to its end (the chunk source is part of the answer). Aborts otherwise.
inline void check_response(ApiResponse& r) {
  if (r.status < 200 || r.status > 599) std::abort();
  if (r.status == 500) std::abort();  // an exception escaped a handler: a defect to fix
  if (r.stream) {
    std::string chunk;
    for (int i = 0; i < 100000 && r.stream(chunk); ++i) chunk.clear();
  }
  if (r.status >= 400 && r.header("Content-Type").value_or("") != "application/problem+json")
    std::abort();
}

}  // namespace agv::fuzz
