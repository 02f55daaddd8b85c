// Site map loading: the 300 m × 200 m site at 5 cm (24 M cells, drawn at build time by
// sim/scenarios/maps/make_warehouse.py) from its files and from memory, its resident memory, and
// the occupied_at lookup, and a lidar scan against the shipped warehouse map (the per-beam grid
// traversal of sim/map_geometry.hpp). Numbers: docs/benchmarks.md ("Site maps").
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sim/lidar.hpp"
#include "sim/site_map.hpp"

namespace agv {
namespace {

/// Resident set size of this process now (MiB), from /proc/self/statm.
double resident_mib() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE)) / 1048576.0;
}

/// The process's peak resident set size (MiB).
double peak_resident_mib() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

const char* const kSiteYaml = AGV_SITE_MAP_DIR "/site.yaml";

/// The grid's own memory, the process's resident memory before the first load, and its peak
/// (which includes the file's bytes and the decoded image while a load runs). The benchmarks
/// run in this order, so the peak of the first is that of one file load.
void report(benchmark::State& state, const SiteMap& map, double rss_before) {
  state.counters["cells"] = static_cast<double>(map.cells.size());
  state.counters["map_MiB"] =
      static_cast<double>(map.cells.capacity() + map.values.capacity()) / 1048576.0;
  state.counters["rss_before_MiB"] = rss_before;
  state.counters["peak_rss_MiB"] = peak_resident_mib();
}

void BM_SiteMapLoadFile(benchmark::State& state) {
  const double rss_before = resident_mib();
  SiteMap kept;
  for (auto _ : state) {
    kept = SiteMap{};  // one map at a time, so that the peak is one load's
    MapResult<SiteMap> r = load_site_map(kSiteYaml);
    if (!r.ok()) {
      state.SkipWithError(r.error().message.c_str());
      return;
    }
    kept = std::move(r).value();
    benchmark::DoNotOptimize(kept.cells.data());
  }
  report(state, kept, rss_before);
}
BENCHMARK(BM_SiteMapLoadFile)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_SiteMapParseMemory(benchmark::State& state) {
  const MapResult<std::vector<std::uint8_t>> yaml = read_map_file(kSiteYaml, "");
  const MapResult<std::vector<std::uint8_t>> image =
      read_map_file(AGV_SITE_MAP_DIR "/site.pgm", "/image");
  if (!yaml.ok() || !image.ok()) {
    state.SkipWithError("no site map: build the agv_bench target (it draws the map)");
    return;
  }
  const std::string text(yaml.value().begin(), yaml.value().end());
  const double rss_before = resident_mib();
  SiteMap kept;
  for (auto _ : state) {
    kept = SiteMap{};
    MapResult<SiteMap> r = parse_site_map(text, image.value());
    kept = std::move(r).value();
    benchmark::DoNotOptimize(kept.cells.data());
  }
  report(state, kept, rss_before);
}
BENCHMARK(BM_SiteMapParseMemory)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_SiteMapOccupiedAt(benchmark::State& state) {
  const MapResult<SiteMap> r = load_site_map(kSiteYaml);
  if (!r.ok()) {
    state.SkipWithError(r.error().message.c_str());
    return;
  }
  const SiteMap& map = r.value();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0.0, map.width * map.resolution_m);
  std::uniform_real_distribution<double> y(0.0, map.height * map.resolution_m);
  std::vector<std::pair<double, double>> points(4096);
  for (auto& p : points) p = {x(rng), y(rng)};
  std::size_t i = 0, hits = 0;
  for (auto _ : state) {
    const auto& [px, py] = points[i++ & 4095];
    hits += map.occupied_at(px, py) ? 1 : 0;
  }
  benchmark::DoNotOptimize(hits);
}
BENCHMARK(BM_SiteMapOccupiedAt);

/// One 360-beam, 4 m scan (the defaults) from a free cell of the warehouse map (60 m × 40 m at
/// 5 cm), poses drawn once with seed 7. Arg 0: the same scans in a world without the map (the
/// cost of the beams alone); 1: with the map's cells traversed along every beam.
void BM_LidarScanWarehouse(benchmark::State& state) {
  const MapResult<SiteMap> r = load_site_map(AGV_SCENARIO_DIR "/maps/warehouse.yaml");
  if (!r.ok()) {
    state.SkipWithError(r.error().message.c_str());
    return;
  }
  World world;
  world.bounds = {0, 0, 60, 40};
  if (state.range(0) != 0) world.map = std::make_shared<const SiteMap>(r.value());
  const SiteMap& map = r.value();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0.0, 60.0), y(0.0, 40.0), th(-3.14, 3.14);
  std::vector<Pose2> poses;
  while (poses.size() < 256) {
    const Pose2 p{x(rng), y(rng), th(rng)};
    if (map.state_at(p.x, p.y) == SiteCell::free) poses.push_back(p);
  }
  const Lidar lidar(LidarParams{});
  LidarScan scan;
  std::size_t i = 0;
  for (auto _ : state) {
    lidar.scan(
        poses[i++ & 255], world, {}, {}, {}, [] { return 0.0; }, scan);
    benchmark::DoNotOptimize(scan.ranges.data());
  }
  state.counters["beams"] = static_cast<double>(scan.ranges.size());
}
BENCHMARK(BM_LidarScanWarehouse)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace agv
