// agv-station: one executable, git-style sub-commands. Thin: each sub-command's options are
// declared and checked here, the work is done by the run_* function of its part.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "server/cli/export_command.hpp"
#include "server/cli/serve_command.hpp"
#include "server/cli/simulate_command.hpp"
#include "server/cli/token_command.hpp"
#include "server/cli/vfh_cases.hpp"
#include "server/core/file_paths.hpp"
#include "server/emulator/vehicle_command.hpp"

namespace {

struct SimulateArgs {
  agv::SimulateOptions sim;
  std::uint64_t seed = 0;
  double duration = 0.0, noise = 0.0;
  bool no_progress = false;
  CLI::Option *seed_opt = nullptr, *duration_opt = nullptr, *noise_opt = nullptr;

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand(
        "simulate",
        "Run a scenario headless as fast as possible; last stdout line is a JSON summary");
    c->add_option("--scenario", sim.scenario_path,
                  "Scenario file (JSON), e.g. sim/scenarios/paper.json")
        ->required();
    c->add_option("--csv", sim.csv_path, "Write telemetry CSV (one row per vehicle per tick)");
    seed_opt = c->add_option("--seed", seed, "Override the scenario's seed");
    duration_opt = c->add_option("--duration", duration, "Override the run's maximum duration, s")
                       ->check(CLI::PositiveNumber);
    noise_opt = c->add_option("--noise", noise, "Lidar range noise standard deviation, m")
                    ->check(CLI::NonNegativeNumber);
    c->add_flag("--no-progress", no_progress, "Never print the progress line");
    c->add_option("--threads", sim.threads,
                  "Threads a step uses (0: every core); the result is the same for any count")
        ->check(CLI::Range(0, 256))
        ->capture_default_str();
    return c;
  }
  int run() {
    if (*seed_opt) sim.seed = seed;
    if (*duration_opt) sim.duration_s = duration;
    if (*noise_opt) sim.noise_stddev_m = noise;
    sim.progress = !no_progress && isatty(STDERR_FILENO);
    return agv::run_simulate(sim, std::cout, std::cerr);
  }
};

struct VfhArgs {
  std::string cases_path, variant_name = "matlab";

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand(
        "vfh", "Run VFH+ on cases in the vfh-golden JSONL format; one JSON line out per case");
    c->add_option("--cases", cases_path, "Cases file (JSONL); - for standard input")->required();
    c->add_option("--variant", variant_name, "matlab | paper | classic")
        ->check(CLI::IsMember({"matlab", "paper", "classic"}));
    return c;
  }
  int run() const {
    const auto variant = agv::parse_vfh_variant(variant_name).value_or(agv::VfhVariant::matlab);
    if (cases_path == "-") return agv::run_vfh_cases(std::cin, std::cout, std::cerr, variant);
    const agv::Status readable = agv::check_input_file(cases_path);
    std::ifstream in;
    if (readable) in.open(cases_path, std::ios::binary);
    if (!in.is_open()) {
      std::cerr << "agv-station vfh: --cases "
                << (readable ? cases_path + " cannot be opened" : readable.problem().detail)
                << "\n";
      return 2;
    }
    return agv::run_vfh_cases(in, std::cout, std::cerr, variant);
  }
};

struct ServeArgs {
  agv::ServeOptions opt;
  std::string speed_text = "1";

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand("serve",
                                 "Run the ground station: embedded simulator, REST API + WebSocket "
                                 "stream, SQLite run store, web/");
    c->add_option("--http", opt.http, "Listen on HOST:PORT (port 0: any free port)")
        ->capture_default_str();
    c->add_option("--db", opt.db, "SQLite database file (created if missing)")
        ->capture_default_str();
    c->add_option("--web", opt.web, "Static files root served at / (default: the checkout's web/)");
    c->add_option("--scenario", opt.scenario,
                  "Scenario shown idle at start and default for missions (default: "
                  "sim/scenarios/paper.json); every *.json beside it is registered too");
    c->add_option("--token", opt.token,
                  "The station's own bearer token, an admin token beside the named ones of "
                  "`agv-station token` (default: $AGV_STATION_TOKEN, else generated once and "
                  "stored 0600 as agv-station.token beside the database)");
    c->add_option("--token-name", opt.token_name,
                  "Name the station's own token acts as, recorded with its operator actions and "
                  "acknowledgements (default: operator)");
    c->add_option("--speed", speed_text,
                  "Simulation speed: real time x SPEED; 0 or max = as fast as possible")
        ->capture_default_str();
    c->add_option("--max-runs", opt.max_runs,
                  "Runs at once, each its own simulated world on its own vehicles (a dispatch on a "
                  "vehicle an active run holds, or one over this number, is 409)")
        ->check(CLI::Range(1, 64))
        ->capture_default_str();
    c->add_option("--threads", opt.threads,
                  "Threads each run's simulation step uses (0: every core); a run's result is the "
                  "same for any count")
        ->check(CLI::Range(0, 256))
        ->capture_default_str();
    c->add_option("--allow-origin", opt.allow_origins,
                  "WebSocket Origin accepted besides the server's own host (repeatable; * = any)");
    opt.mavlink_udp = "127.0.0.1:14550";  // the ground-station convention
    opt.json_udp = "127.0.0.1:14560";
    c->add_option("--mavlink-udp", opt.mavlink_udp,
                  "MAVLink vehicles: bind UDP HOST:PORT (port 0: any free port; off: none)")
        ->capture_default_str();
    c->add_option("--json-udp", opt.json_udp,
                  "JSON-over-UDP vehicles and pose streams: bind UDP HOST:PORT (off: none)")
        ->capture_default_str();
    c->add_option("--mqtt", opt.mqtt,
                  "VDA 5050 vehicles: the MQTT broker, mqtt://HOST:PORT or mqtts://HOST:PORT "
                  "(credentials from AGV_MQTT_USERNAME / AGV_MQTT_PASSWORD; off: none)")
        ->capture_default_str();
    c->add_option("--foxglove", opt.foxglove,
                  "Live Foxglove WebSocket endpoint (foxglove.websocket.v1): listen on "
                  "HOST:PORT, e.g. 127.0.0.1:8765 (port 0: any free port; off: none)")
        ->capture_default_str();
    return c;
  }
  int run() {
    opt.speed = agv::parse_speed(speed_text);
    if (opt.speed < 0.0) {
      std::cerr << "agv-station serve: --speed must be a number >= 0 or max, got " << speed_text
                << "\n";
      return 2;
    }
    return agv::run_serve(opt);
  }
};

/// "x,y,theta": three finite numbers.
std::optional<agv::Pose2> parse_pose(const std::string& t) {
  agv::Pose2 p;
  char c1 = 0, c2 = 0;
  std::istringstream in(t);
  if (!(in >> p.x >> c1 >> p.y >> c2 >> p.theta) || c1 != ',' || c2 != ',' ||
      !(in >> std::ws).eof() || !std::isfinite(p.x) || !std::isfinite(p.y) ||
      !std::isfinite(p.theta))
    return std::nullopt;
  return p;
}

/// "lat,lon[,alt]" in degrees and metres, latitude and longitude in range.
std::optional<agv::GpsOrigin> parse_origin(const std::string& t) {
  agv::GpsOrigin o;
  char c1 = 0, c2 = 0;
  std::istringstream in(t);
  bool ok = static_cast<bool>(in >> o.lat_deg >> c1 >> o.lon_deg) && c1 == ',';
  if (ok && !(in >> std::ws).eof())
    ok = static_cast<bool>(in >> c2 >> o.alt_m) && c2 == ',' && (in >> std::ws).eof();
  if (!ok || !(o.lat_deg >= -90 && o.lat_deg <= 90) || !(o.lon_deg >= -180 && o.lon_deg <= 180) ||
      !std::isfinite(o.alt_m))
    return std::nullopt;
  return o;
}

struct VehicleArgs {
  agv::VehicleOptions veh;
  std::string protocol = "mavlink", autopilot = "ardupilot", origin_text;
  std::vector<std::string> pose_texts;

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand("vehicle",
                                 "Emulate a real vehicle over UDP (MAVLink rover or JSON robot) "
                                 "with the simulator's kinematics");
    c->add_option("--protocol", protocol, "mavlink | json")
        ->check(CLI::IsMember({"mavlink", "json"}))
        ->capture_default_str();
    c->add_option("--id", veh.ids, "Vehicle id (repeatable with --protocol json --mocap)")
        ->required();
    c->add_option("--gcs", veh.gcs,
                  "Station HOST:PORT (default 127.0.0.1:14550 for mavlink, :14560 for json)");
    c->add_option("--pose", pose_texts,
                  "Start pose x,y,theta in m, m, rad (ENU; repeatable, one per --id)");
    c->add_option("--system-id", veh.system_id,
                  "MAVLink system id (default: the number ending the id)")
        ->check(CLI::Range(1, 255));
    c->add_option("--autopilot", autopilot, "MAVLink behaviour: ardupilot | px4")
        ->check(CLI::IsMember({"ardupilot", "px4"}))
        ->capture_default_str();
    c->add_option("--rate-hz", veh.rate_hz, "Pose stream rate, Hz")->capture_default_str();
    c->add_option("--duration", veh.duration_s,
                  "Exit after this many seconds (0: until SIGINT/SIGTERM)")
        ->check(CLI::NonNegativeNumber);
    c->add_flag("--mocap", veh.mocap,
                "json: stream every --id's pose in one motion-capture packet");
    c->add_option("--origin", origin_text,
                  "mavlink: EKF origin lat,lon[,alt] in deg, deg, m AMSL, or none (no origin "
                  "until the station sends SET_GPS_GLOBAL_ORIGIN); default "
                  "-35.363261,149.165230,584");
    c->add_option("--report", veh.report_path,
                  "Write a JSON report on exit (commands, forwarded states, pose)");
    return c;
  }
  int run() {
    veh.protocol = protocol == "json" ? agv::VehicleSource::json : agv::VehicleSource::mavlink;
    veh.autopilot = agv::parse_autopilot(autopilot).value_or(agv::Autopilot::ardupilot);
    for (const std::string& t : pose_texts) {
      const std::optional<agv::Pose2> p = parse_pose(t);
      if (!p) {
        std::cerr << "agv-station vehicle: --pose must be x,y,theta (three finite numbers), got "
                  << t << "\n";
        return 2;
      }
      veh.poses.push_back(*p);
    }
    if (origin_text == "none") {
      veh.origin.reset();
    } else if (!origin_text.empty()) {
      const std::optional<agv::GpsOrigin> o = parse_origin(origin_text);
      if (!o) {
        std::cerr << "agv-station vehicle: --origin must be lat,lon[,alt] (deg -90..90, deg "
                     "-180..180, m) or none, got "
                  << origin_text << "\n";
        return 2;
      }
      veh.origin = *o;
    }
    return agv::run_vehicle(veh);
  }
};

struct ExportArgs {
  agv::ExportCommandOptions opt;
  bool no_zstd = false;

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand(
        "export", "Write a stored run as an MCAP file (open it in Foxglove or Lichtblick)");
    c->add_option("--db", opt.db_path, "The station's database file")->required();
    c->add_option("--run", opt.run_id, "Run id, e.g. r-0001734500000000-1a2b3c4d")->required();
    c->add_option("--out", opt.out_path, "The MCAP file to write, e.g. run.mcap")->required();
    c->add_flag("--no-zstd", no_zstd, "Store chunks uncompressed");
    return c;
  }
  int run() {
    opt.zstd = !no_zstd;
    return agv::run_export(opt, std::cout, std::cerr);
  }
};

struct TokenArgs {
  agv::TokenCommandOptions opt;
  CLI::App *add_cmd = nullptr, *list_cmd = nullptr, *revoke_cmd = nullptr;

  CLI::App* add(CLI::App& app) {
    auto* c = app.add_subcommand(
        "token", "Named API tokens with roles (viewer, operator, admin): add, list, revoke");
    c->require_subcommand(1);
    add_cmd = c->add_subcommand("add", "Make a token; prints it once (only its SHA-256 is kept)");
    add_cmd->add_option("--role", opt.role, "viewer | operator | admin")->required();
    add_cmd->add_option("--name", opt.name, "Its holder's name (1..64 of A-Z a-z 0-9 . _ -)")
        ->required();
    list_cmd = c->add_subcommand("list", "Names, roles, created and revoked times (never a hash)");
    revoke_cmd = c->add_subcommand("revoke", "Revoke a token at once (its name is never reused)");
    revoke_cmd->add_option("--name", opt.name, "The token's name")->required();
    for (CLI::App* s : {add_cmd, list_cmd, revoke_cmd})
      s->add_option("--db", opt.db_path, "The station's database file")->capture_default_str();
    return c;
  }
  int run() {
    using Action = agv::TokenCommandOptions::Action;
    opt.action = *add_cmd ? Action::add : *revoke_cmd ? Action::revoke : Action::list;
    return agv::run_token(opt, std::cout, std::cerr);
  }
};

}  // namespace

/// Exit codes: 0 done, 2 the command line or an input is wrong (a message says which), 1 the work
/// failed on the way (a write, a socket); an exception escaping a command is a defect, reported.
int main(int argc, char** argv) {
  CLI::App app{
      "agv-station: ground station and simulator for formations of differential-drive AGVs"};
  app.set_version_flag("--version", std::string("agv-station ") + AGV_VERSION);
  app.require_subcommand(1);

  SimulateArgs simulate;
  VfhArgs vfh;
  ServeArgs serve;
  VehicleArgs vehicle;
  ExportArgs exporter;
  TokenArgs tokens;
  CLI::App* simulate_cmd = simulate.add(app);
  CLI::App* vfh_cmd = vfh.add(app);
  CLI::App* serve_cmd = serve.add(app);
  CLI::App* vehicle_cmd = vehicle.add(app);
  CLI::App* export_cmd = exporter.add(app);
  CLI::App* token_cmd = tokens.add(app);

  try {
    if (argc > 1 && argv[1][0] != '-') app.get_subcommand(argv[1]);
  } catch (const CLI::OptionNotFound&) {
    std::cerr << "agv-station: unknown sub-command '" << argv[1] << "' (--help lists them)\n";
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help and --version print and succeed
  }
  try {
    if (*vehicle_cmd) return vehicle.run();
    if (*serve_cmd) return serve.run();
    if (*simulate_cmd) return simulate.run();
    if (*vfh_cmd) return vfh.run();
    if (*export_cmd) return exporter.run();
    if (*token_cmd) return tokens.run();
  } catch (const std::exception& e) {
    std::cerr << "agv-station: internal error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
