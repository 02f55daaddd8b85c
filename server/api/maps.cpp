// GET /maps/occupancy: an occupancy grid (a run's live grid, a finished run's stored one, or the
// idle world's), with an ETag of run and revision so that a client polls with If-None-Match.
#include "server/api/handlers.hpp"
#include "server/runs/run_manager.hpp"
#include "server/store/run_store.hpp"

namespace agv::api {

namespace {

// A stored grid as a snapshot; its revision is the time it was stored.
std::shared_ptr<const GridSnapshot> snapshot_of(const GridRecord& rec) {
  auto s = std::make_shared<GridSnapshot>();
  s->run_id = rec.run_id;
  s->revision = static_cast<std::uint64_t>(rec.stored_at_ms);
  s->resolution_m = rec.resolution_m;
  s->origin_x_m = rec.origin_x_m;
  s->origin_y_m = rec.origin_y_m;
  s->width = rec.width;
  s->height = rec.height;
  s->cells = rec.cells;
  return s;
}

// "<run id or idle>-<revision>", quoted.
std::string etag_of(const GridSnapshot& g) {
  return "\"" + (g.run_id.empty() ? std::string("idle") : g.run_id) + "-" +
         std::to_string(g.revision) + "\"";
}

}  // namespace

ApiResponse get_occupancy(const ApiServices& api, const RequestContext& request) {
  std::shared_ptr<const GridSnapshot> g;
  const std::string run_id = request.query_value("run_id").value_or("");
  if (run_id.empty()) {
    g = api.runs.snapshot()->grid;
  } else if (!(g = api.runs.live_grid(run_id))) {  // not an active run: its stored grid
    auto rec = api.store.get_grid(run_id);
    if (!rec) return not_found("no stored grid for run " + run_id);
    g = snapshot_of(*rec);
  }
  if (!g) return not_found("no grid yet");
  const std::string etag = etag_of(*g);
  if (auto inm = request.header("if-none-match"); inm && (*inm == etag || *inm == "*")) {
    ApiResponse r = empty_response(304);
    r.headers.emplace_back("ETag", etag);
    return r;
  }
  ApiResponse r = json_response(200, grid_json(*g));
  r.headers.emplace_back("ETag", etag);
  r.headers.emplace_back("Cache-Control", "no-cache");
  return r;
}

}  // namespace agv::api
