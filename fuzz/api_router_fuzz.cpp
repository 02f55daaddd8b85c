// libFuzzer target: arbitrary requests into the REST router (Api::handle: request in, response
// out, no sockets) of a station on a temporary database. The input is "METHOD TARGET\n" and the
// body after the first line end; with the first byte '!' the request carries no token. Checked:
// a status, problem+json on every error, never a 500 (an exception a handler let through).
// A run the fuzzer manages to start is canceled at once, so that the next inputs do not wait.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz/fuzz_api_env.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static agv::fuzz::FuzzApi env;
  std::string_view in(reinterpret_cast<const char*>(data), size);
  bool auth = true;
  if (!in.empty() && in.front() == '!') {
    auth = false;
    in.remove_prefix(1);
  }
  const std::size_t eol = in.find('\n');
  const std::string_view line = in.substr(0, eol);
  const std::string body(eol == std::string_view::npos ? std::string_view{} : in.substr(eol + 1));
  const std::size_t sp = line.find(' ');
  if (sp == std::string_view::npos) return 0;
  const std::string method(line.substr(0, sp));
  std::string target(line.substr(sp + 1));
  if (target.rfind("/api", 0) != 0) target = "/api/v1/" + target;
  agv::ApiResponse r = env.call(method, target, body, auth);
  agv::fuzz::check_response(r);
  if (method == "POST" && r.status / 100 == 2) {
    const nlohmann::json j = nlohmann::json::parse(r.body, nullptr, false);
    if (j.is_object() && j.contains("id") && j["id"].is_string() &&
        j["id"].get<std::string>().rfind("r-", 0) == 0)
      env.call("POST", "/api/v1/runs/" + j["id"].get<std::string>() + "/cancellation");
  }
  return 0;
}
