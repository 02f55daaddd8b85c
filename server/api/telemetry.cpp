// GET /runs/{id}/telemetry: a run's samples as JSON ({"samples": [...]}) or CSV, streamed in
// chunks, filtered by vehicle and time window and decimated to a maximum rate per vehicle.
#include <optional>
#include <unordered_map>

#include "server/api/handlers.hpp"
#include "server/api/views.hpp"
#include "server/store/run_store.hpp"
#include "server/store/sample_cursor.hpp"
#include "server/telemetry/sample.hpp"

namespace agv::api {

namespace {

// Telemetry streamed in chunks: each chunk is one batch of the store's SampleCursor (a fresh
// bounded query continuing after the last row read), so neither the store nor this side ever
// holds more than one chunk. Decimation (max_rate_hz) is applied here, per vehicle; every row
// read counts towards the chunk, decimated or not.
struct TelemetryCursor {
  SampleQuery query;
  std::optional<SampleCursor> rows;  ///< set once the filters are read
  bool csv = true;
  std::size_t chunk_rows = 2000;
  std::unordered_map<std::string, std::string> roles;   ///< vehicle id → role; absent = "idle"
  std::unordered_map<std::string, double> last_passed;  ///< vehicle id → t_s of its last row out
  double max_rate_hz = 0.0;
  bool started = false;
  bool done = false;
  bool first_row = true;

  bool next(std::string& chunk) {
    chunk.clear();
    if (done) return false;
    if (!started) {
      started = true;
      chunk += csv ? telemetry_csv_header() : "{\"samples\":[";
    }
    const bool ok = rows->next_batch(chunk_rows, [&](const SampleRow& r) {
      if (!decimated_out(r)) append(chunk, r);
      return true;
    });
    if (!ok || rows->done()) {
      done = true;
      if (!csv) chunk += ok ? "]}" : "],\"error\":\"database error while streaming\"}";
    }
    return !chunk.empty() || !done;
  }

  // True when the vehicle's last row passed on is less than 1/max_rate_hz (less 1 µs) ago;
  // otherwise the row passes and becomes the vehicle's last.
  bool decimated_out(const SampleRow& r) {
    if (max_rate_hz <= 0.0) return false;
    auto it = last_passed.find(r.vehicle_id);
    if (it != last_passed.end() && r.t_s - it->second < 1.0 / max_rate_hz - 1e-6) return true;
    last_passed[r.vehicle_id] = r.t_s;
    return false;
  }

  void append(std::string& out, const SampleRow& r) {
    const auto role_it = roles.find(r.vehicle_id);
    const std::string role = role_it == roles.end() ? "idle" : role_it->second;
    if (csv) {
      append_telemetry_csv_row(out, r, role);
    } else {
      if (!first_row) out.push_back(',');
      first_row = false;
      out += sample_json(r, role).dump();
    }
  }
};

Problem bad_filter(const char* detail) { return Problem::of(Problem::Kind::bad_request, detail); }

// The query's filters into the cursor; bad_request on a bad value.
Status read_filters(const RequestContext& request, TelemetryCursor& cur) {
  if (auto v = request.query_value("vehicle_id"); v && !v->empty()) cur.query.vehicle_id = *v;
  double d = 0.0;
  if (auto v = request.query_value("from")) {
    if (!parse_double(*v, d))
      return bad_filter("from must be a number (seconds of simulation time)");
    cur.query.from_s = d;
  }
  if (auto v = request.query_value("to")) {
    if (!parse_double(*v, d)) return bad_filter("to must be a number (seconds of simulation time)");
    cur.query.to_s = d;
  }
  if (auto v = request.query_value("max_rate_hz")) {
    if (!parse_double(*v, d) || d < 0.0) return bad_filter("max_rate_hz must be a number >= 0");
    cur.max_rate_hz = d;
  }
  return Ok{};
}

// format=json|csv; without it, CSV when the Accept header names text/csv, else JSON. Empty when
// the format is neither.
std::string requested_format(const RequestContext& request) {
  std::string format = request.query_value("format").value_or("");
  if (format.empty()) {
    const bool accepts_csv =
        request.header("accept").value_or("").find("text/csv") != std::string::npos;
    format = accepts_csv ? "csv" : "json";
  }
  return format == "json" || format == "csv" ? format : "";
}

}  // namespace

ApiResponse get_telemetry(const ApiServices& api, const RequestContext& request) {
  auto run = api.store.get_run(request.param(0));
  if (!run) return not_found("no run " + request.param(0));
  auto cur = std::make_shared<TelemetryCursor>();
  cur->chunk_rows = std::max<std::size_t>(api.options.telemetry_chunk_rows, 1);
  cur->query.run_id = run->id;
  if (Status filters = read_filters(request, *cur); !filters) return respond(filters.problem());
  const std::string format = requested_format(request);
  if (format.empty()) return bad_request("format must be json or csv");
  cur->csv = format == "csv";
  for (const auto& v : run->vehicles) cur->roles[v.vehicle_id] = v.role;
  cur->rows.emplace(api.store, cur->query);
  ApiResponse r;
  r.headers.emplace_back("Content-Type", cur->csv ? "text/csv; charset=utf-8" : kJsonType);
  r.stream = [cur](std::string& chunk) { return cur->next(chunk); };
  return r;
}

}  // namespace agv::api
