// RunMcapExport: the run's samples in time order become, per recorded step, one /tf message,
// one /scene formation update and per vehicle one pose and one state message; events are merged
// in by time; the grid and the metadata close the file.
#include "server/foxglove/run_export.hpp"

#include <algorithm>
#include <limits>
#include <map>
#include <unordered_map>

#include "server/foxglove/topics.hpp"
#include "server/scenario/scenario_loader.hpp"
#include "server/store/sample_cursor.hpp"

namespace agv::foxglove {

namespace {

struct VehicleChannels {
  std::uint16_t pose = 0;
  std::uint16_t state = 0;
  std::string role;
};

/// What the scene needs from the run's configuration snapshot; an unreadable scenario leaves
/// the world empty (the samples still export).
struct RunScene {
  WorldScene scene;
  std::vector<SceneVehicle> vehicles;
  std::string leader;
};

RunScene scene_of(const RunRecord& run) {
  RunScene s;
  const std::optional<Scenario> load = run_scenario(run);
  if (!load) return s;
  const Scenario& sc = *load;
  s.scene = world_scene(sc);
  s.leader = sc.mission.leader;
  for (const VehicleSpec& v : sc.vehicles)
    s.vehicles.push_back({v.id, v.body_radius_m, v.id == sc.mission.leader});
  return s;
}

}  // namespace

std::optional<Scenario> run_scenario(const RunRecord& run) {
  if (!run.config.is_object() || !run.config.contains("scenario")) return std::nullopt;
  Result<StationScenario> load = parse_scenario_json(run.config["scenario"]);
  if (!load) return std::nullopt;
  Scenario world = std::move(load).value();  // the scene needs the simulator's part only
  return world;
}

namespace {

std::vector<EventRow> all_events(RunStore& store, const std::string& run_id) {
  std::vector<EventRow> out;
  std::string token;
  do {
    Result<EventPage> page = store.list_events(run_id, 500, token);
    if (!page) break;
    for (EventRow& e : page->events) out.push_back(std::move(e));
    token = page->next_page_token;
  } while (!token.empty());
  return out;
}

}  // namespace

struct RunMcapExport::Impl {
  RunStore* store = nullptr;
  RunRecord run;
  RunScene scene;
  std::int64_t start_ms = 0;
  std::string pending;  ///< the writer's bytes not yet handed out
  std::unique_ptr<mcap::Writer> writer;
  std::unique_ptr<SampleCursor> cursor;
  std::size_t batch_rows = 4000;
  std::uint16_t tf = 0, scene_channel = 0, events_channel = 0, grid_channel = 0;
  std::unordered_map<std::string, VehicleChannels> vehicles;
  std::map<std::uint16_t, std::uint32_t> sequence;  ///< next sequence number per channel
  std::vector<EventRow> events;
  std::size_t next_event = 0;
  std::vector<SampleRow> step;  ///< the rows of the step being read (same t_s)
  double last_t_s = 0.0;
  bool finished = false;
  std::string error;

  std::map<SchemaKind, std::uint16_t> schema_ids;

  std::uint16_t channel(SchemaKind kind, const std::string& topic) {
    return writer->add_channel(schema_ids.at(kind), topic, "json");
  }

  void put(std::uint16_t ch, std::uint64_t t_ns, const nlohmann::json& message) {
    writer->write_message(ch, sequence[ch]++, t_ns, t_ns, message.dump());
  }
  std::uint64_t ns(double t_s) const { return time_ns(start_ms, t_s); }

  void start();
  VehicleChannels& vehicle(const std::string& id);
  void on_row(const SampleRow& row);
  void flush_step();
  void events_until(double t_s);
  void finish();
};

void RunMcapExport::Impl::start() {
  for (SchemaKind k :
       {SchemaKind::frame_transforms, SchemaKind::pose_in_frame, SchemaKind::scene_update,
        SchemaKind::grid, SchemaKind::log, SchemaKind::vehicle_state}) {
    const SchemaText& s = schema(k);
    schema_ids[k] = writer->add_schema(s.name, "jsonschema", s.json_schema);
  }
  tf = channel(SchemaKind::frame_transforms, std::string{kTransformsTopic});
  scene_channel = channel(SchemaKind::scene_update, std::string{kSceneTopic});
  events_channel = channel(SchemaKind::log, std::string{kEventsTopic});
  grid_channel = channel(SchemaKind::grid, std::string{kGridTopic});
  for (const RunVehicle& v : run.vehicles) vehicle(v.vehicle_id).role = v.role;
  put(scene_channel, ns(0.0), scene_world(ns(0.0), scene.scene, scene.vehicles, run.id));
}

VehicleChannels& RunMcapExport::Impl::vehicle(const std::string& id) {
  auto it = vehicles.find(id);
  if (it != vehicles.end()) return it->second;
  VehicleChannels c;
  c.pose = channel(SchemaKind::pose_in_frame, pose_topic(id));
  c.state = channel(SchemaKind::vehicle_state, state_topic(id));
  c.role = "idle";
  return vehicles.emplace(id, c).first->second;
}

void RunMcapExport::Impl::on_row(const SampleRow& row) {
  if (!step.empty() && row.t_s != step.front().t_s) flush_step();
  events_until(row.t_s);
  const VehicleChannels& c = vehicle(row.vehicle_id);
  const std::uint64_t t = ns(row.t_s);
  put(c.pose, t, pose_in_frame(t, row));
  put(c.state, t, vehicle_state(row, c.role));
  step.push_back(row);
  last_t_s = row.t_s;
}

void RunMcapExport::Impl::flush_step() {
  if (step.empty()) return;
  const double t_s = step.front().t_s;
  const std::uint64_t t = ns(t_s);
  put(tf, t, frame_transforms(t, step));
  put(scene_channel, t, scene_formation(t, t_s, scene.scene.world, step, scene.leader));
  step.clear();
}

void RunMcapExport::Impl::events_until(double t_s) {
  for (; next_event < events.size() && events[next_event].t_s <= t_s; ++next_event) {
    const EventRow& e = events[next_event];
    const std::uint64_t t = ns(e.t_s);
    put(events_channel, t, log_line(t, e.kind, e.vehicle_id, e.other, e.detail));
  }
}

void RunMcapExport::Impl::finish() {
  flush_step();
  events_until(std::numeric_limits<double>::infinity());
  if (auto g = store->get_grid(run.id)) {
    const GridView view{.resolution_m = g->resolution_m,
                        .origin_x_m = g->origin_x_m,
                        .origin_y_m = g->origin_y_m,
                        .width = g->width,
                        .height = g->height,
                        .cells = {reinterpret_cast<const char*>(g->cells.data()), g->cells.size()}};
    put(grid_channel, ns(last_t_s), grid(ns(last_t_s), view));
  }
  mcap::StringMap meta{{"id", run.id},
                       {"status", std::string{to_string(run.status)}},
                       {"created_at_ms", std::to_string(run.created_at_ms)},
                       {"config", run.config.dump()},
                       {"summary", run.summary.dump()}};
  if (run.state_hash) meta["state_hash"] = *run.state_hash;
  if (run.error) meta["error"] = *run.error;
  writer->write_metadata("run", meta);
  writer->close();
  finished = true;
}

Result<std::unique_ptr<RunMcapExport>> RunMcapExport::open(RunStore& store,
                                                           const std::string& run_id,
                                                           const ExportOptions& options) {
  auto run = store.get_run(run_id);
  if (!run) return Problem::of(Problem::Kind::not_found, "no run " + run_id);
  auto impl = std::make_unique<Impl>();
  Impl& m = *impl;
  m.store = &store;
  m.run = std::move(*run);
  m.scene = scene_of(m.run);
  m.start_ms = m.run.started_at_ms.value_or(m.run.created_at_ms);
  m.batch_rows = std::max<std::size_t>(options.batch_rows, 1);
  mcap::WriterOptions w;
  w.library = "agv-station " AGV_VERSION;
  w.compression = options.compression;
  w.chunk_size_bytes = options.chunk_size_bytes;
  Impl* raw = impl.get();
  m.writer = std::make_unique<mcap::Writer>(
      [raw](std::string_view bytes) {
        raw->pending.append(bytes);
        return true;
      },
      w);
  m.events = all_events(store, m.run.id);
  SampleQuery query;
  query.run_id = m.run.id;
  m.cursor = std::make_unique<SampleCursor>(store, query);
  m.start();
  return std::unique_ptr<RunMcapExport>(new RunMcapExport(std::move(impl)));
}

RunMcapExport::RunMcapExport(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RunMcapExport::~RunMcapExport() = default;

bool RunMcapExport::next(std::string& chunk) {
  Impl& m = *impl_;
  chunk.clear();
  while (m.pending.empty() && !m.finished && m.error.empty()) {
    std::string db_error;
    const bool ok = m.cursor->next_batch(
        m.batch_rows,
        [&m](const SampleRow& r) {
          m.on_row(r);
          return true;
        },
        &db_error);
    if (!ok)
      m.error = "database error while exporting: " + db_error;
    else if (m.cursor->done())
      m.finish();
  }
  chunk.swap(m.pending);
  return !chunk.empty();
}

const std::string& RunMcapExport::error() const { return impl_->error; }
const mcap::Statistics& RunMcapExport::statistics() const { return impl_->writer->statistics(); }
std::uint64_t RunMcapExport::bytes_written() const { return impl_->writer->bytes_written(); }

}  // namespace agv::foxglove
