#pragma once
// The server's one clock. Wall time (Unix milliseconds) is what is stored and shown; steady time
// is what intervals, timeouts and rates are measured with (it never jumps).
#include <chrono>
#include <cstdint>

namespace agv {

/// Nanoseconds since the Unix epoch (system clock): timestamps sent on the wire.
inline std::int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// Milliseconds since the Unix epoch (system clock): timestamps stored and shown.
inline std::int64_t wall_ms() { return wall_ns() / 1'000'000; }

/// Milliseconds of the steady clock (arbitrary origin): for intervals only.
inline std::int64_t steady_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Seconds elapsed on the steady clock since `t0`.
inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace agv
