// MAVLink parse + dispatch throughput on one core. Goal: >= 200,000 frames/s.
// A stream of datagrams like a rover's telemetry: each datagram carries HEARTBEAT, ATTITUDE and
// LOCAL_POSITION_NED (the last truncated by its zero vz), so every frame is CRC-checked,
// zero-filled, decoded into the variant and dispatched with std::visit.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <variant>
#include <vector>

#include "server/link/mavlink/mavlink.hpp"

namespace {

namespace mav = agv::mavlink;

std::vector<std::vector<std::uint8_t>> make_datagrams(int count, int frames_per_datagram) {
  std::vector<std::vector<std::uint8_t>> out;
  std::uint8_t seq = 0;
  for (int i = 0; i < count; ++i) {
    std::vector<std::uint8_t> d;
    for (int k = 0; k < frames_per_datagram; ++k) {
      mav::Message m;
      switch (k % 3) {
        case 0:
          m = mav::Heartbeat{15, 10, 3, 217, 4, 3};
          break;
        case 1:
          m = mav::Attitude{static_cast<std::uint32_t>(i), 0.01F, -0.02F, 1.2F, 0, 0, 0.1F};
          break;
        default:
          m = mav::LocalPositionNed{static_cast<std::uint32_t>(i),
                                    1.5F + static_cast<float>(i),
                                    -2.0F,
                                    0.0F,
                                    0.4F,
                                    0.1F,
                                    0.0F};
      }
      const auto f = mav::encode(m, 1, 1, seq++);
      d.insert(d.end(), f.begin(), f.end());
    }
    out.push_back(std::move(d));
  }
  return out;
}

struct Sink {
  double x = 0, yaw = 0;
  std::uint64_t heartbeats = 0;
  void operator()(const mav::Frame& f) {
    std::visit(
        [&](const auto& m) {
          using T = std::decay_t<decltype(m)>;
          if constexpr (std::is_same_v<T, mav::LocalPositionNed>)
            x += m.x;
          else if constexpr (std::is_same_v<T, mav::Attitude>)
            yaw += m.yaw;
          else if constexpr (std::is_same_v<T, mav::Heartbeat>)
            ++heartbeats;
        },
        f.message);
  }
};

void BM_MavlinkParseDispatch(benchmark::State& state) {
  const int per = static_cast<int>(state.range(0));
  const auto datagrams = make_datagrams(256, per);
  mav::Parser parser;
  Sink sink;
  std::int64_t frames = 0;
  for (auto _ : state) {
    for (const auto& d : datagrams) parser.parse_datagram(d, sink);
    frames += static_cast<std::int64_t>(datagrams.size()) * per;
  }
  benchmark::DoNotOptimize(sink);
  if (parser.stats().crc_errors != 0 || parser.stats().garbage_bytes != 0) {
    state.SkipWithError("stream did not parse cleanly");
  }
  state.SetItemsProcessed(frames);  // items/s = frames/s
}
BENCHMARK(BM_MavlinkParseDispatch)->Arg(1)->Arg(3)->Arg(12);

void BM_MavlinkEncodeSetpoint(benchmark::State& state) {
  std::array<std::uint8_t, mav::kMaxFrameLen> buf{};
  std::uint8_t seq = 0;
  for (auto _ : state) {
    const auto sp = mav::body_velocity_setpoint(0.5, 0.2, 1, 1, 1000);
    benchmark::DoNotOptimize(mav::encode(sp, 255, 190, seq++, buf));
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}
BENCHMARK(BM_MavlinkEncodeSetpoint);

}  // namespace
