#pragma once
// CommandSender: the GCS side of the MAVLink command protocol for one COMMAND_LONG at a time to
// one vehicle. It sends the command, resends it (confirmation 0, 1, 2, ...) every timeout while no
// COMMAND_ACK comes, and completes on the ACK (accepted, or refused with its MAV_RESULT) or when
// 1 + retries sends went unanswered. Pure logic: the caller passes the time and the function that
// puts the frame on the wire, so it runs without a socket or a clock of its own.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "server/link/mavlink/mavlink.hpp"

namespace agv {

/// The system and component a frame is addressed to (the vehicle's autopilot).
struct MavlinkTarget {
  std::uint8_t system = 0;
  std::uint8_t component = 0;
};

struct CommandSenderOptions {
  double timeout_s = 1.0;  ///< [s] resend interval while no COMMAND_ACK; IN_PROGRESS restarts it
  int retries = 3;         ///< resends after the first send; the next timeout ends the command
};

namespace mav_result {  // MAV_RESULT values the senders tell apart
inline constexpr std::uint8_t kAccepted = 0;
inline constexpr std::uint8_t kInProgress = 5;
}  // namespace mav_result

/// "MAV_RESULT_DENIED" etc.; "MAV_RESULT_?" for a value we do not know.
const char* mav_result_name(std::uint8_t result);
/// "MAV_RESULT_DENIED (2)": how a refusal is named in a vehicle's detail and events.
std::string mav_result_text(std::uint8_t result);

class CommandSender {
 public:
  using Send = std::function<void(const mavlink::CommandLong&)>;
  enum class Outcome { accepted, refused, timed_out };
  /// How a command ended.
  struct Done {
    Outcome outcome = Outcome::accepted;
    std::uint8_t result = 0;  ///< the ACK's MAV_RESULT (accepted, refused)
    int attempts = 0;         ///< sends made
    bool accepted() const { return outcome == Outcome::accepted; }
    /// "accepted", "refused: MAV_RESULT_DENIED (2)", "timed out: no COMMAND_ACK after 4 attempts".
    std::string text() const;
  };

  explicit CommandSender(CommandSenderOptions options = {}) : options_(options) {}

  /// Replaces whatever was in flight with `cmd` (its target and confirmation are filled in on
  /// each send). Nothing goes out yet: the first send is due at once, at the next poll.
  void start(const mavlink::CommandLong& cmd);
  /// Forgets the command in flight: no more sends, no outcome.
  void cancel() { active_ = false; }
  bool active() const { return active_; }
  /// Sends of the command in flight so far (0 before the first).
  int attempts() const { return attempts_; }
  const mavlink::CommandLong& command() const { return cmd_; }

  /// When a send is due: after 1 + retries sends the command times out, else it goes (again) to
  /// `to` through `send`. Nullopt while it is still in flight (or nothing is).
  std::optional<Done> poll(double now, MavlinkTarget to, const Send& send);
  /// True when `ack` answers the command in flight (same MAV_CMD).
  bool awaits(const mavlink::CommandAck& ack) const {
    return active_ && ack.command == cmd_.command;
  }
  /// An answer: IN_PROGRESS waits one more timeout without a resend (nullopt); any other result
  /// completes the command. Nullopt and no change for an ACK that does not answer it.
  std::optional<Done> on_ack(const mavlink::CommandAck& ack, double now);

 private:
  CommandSenderOptions options_;
  mavlink::CommandLong cmd_;
  bool active_ = false;
  int attempts_ = 0;
  double next_send_s_ = 0;  ///< a poll at or after this sends or times out
};

}  // namespace agv
