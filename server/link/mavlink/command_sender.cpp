// CommandSender: one COMMAND_LONG in flight, resent until its COMMAND_ACK or the last retry.
#include "server/link/mavlink/command_sender.hpp"

#include <limits>

namespace agv {

const char* mav_result_name(std::uint8_t result) {
  switch (result) {
    case 0:
      return "MAV_RESULT_ACCEPTED";
    case 1:
      return "MAV_RESULT_TEMPORARILY_REJECTED";
    case 2:
      return "MAV_RESULT_DENIED";
    case 3:
      return "MAV_RESULT_UNSUPPORTED";
    case 4:
      return "MAV_RESULT_FAILED";
    case 5:
      return "MAV_RESULT_IN_PROGRESS";
    case 6:
      return "MAV_RESULT_CANCELLED";
    default:
      return "MAV_RESULT_?";
  }
}

std::string mav_result_text(std::uint8_t result) {
  return std::string(mav_result_name(result)) + " (" + std::to_string(result) + ")";
}

std::string CommandSender::Done::text() const {
  switch (outcome) {
    case Outcome::accepted:
      return "accepted";
    case Outcome::refused:
      return "refused: " + mav_result_text(result);
    case Outcome::timed_out:
      return "timed out: no COMMAND_ACK after " + std::to_string(attempts) + " attempts";
  }
  return {};
}

void CommandSender::start(const mavlink::CommandLong& cmd) {
  cmd_ = cmd;
  active_ = true;
  attempts_ = 0;
  next_send_s_ = -std::numeric_limits<double>::infinity();
}

std::optional<CommandSender::Done> CommandSender::poll(double now, MavlinkTarget to,
                                                       const Send& send) {
  if (!active_ || now < next_send_s_) return std::nullopt;
  if (attempts_ > options_.retries) {
    active_ = false;
    return Done{Outcome::timed_out, 0, attempts_};
  }
  cmd_.target_system = to.system;
  cmd_.target_component = to.component;
  cmd_.confirmation = static_cast<std::uint8_t>(attempts_);  // 0 first, +1 per retransmission
  ++attempts_;
  next_send_s_ = now + options_.timeout_s;
  send(cmd_);
  return std::nullopt;
}

std::optional<CommandSender::Done> CommandSender::on_ack(const mavlink::CommandAck& ack,
                                                         double now) {
  if (!awaits(ack)) return std::nullopt;
  if (ack.result == mav_result::kInProgress) {  // still working: wait, do not resend
    next_send_s_ = now + options_.timeout_s;
    return std::nullopt;
  }
  active_ = false;
  return Done{ack.result == mav_result::kAccepted ? Outcome::accepted : Outcome::refused,
              ack.result, attempts_};
}

}  // namespace agv
