// MissionUpload: MISSION_COUNT → the vehicle's item requests → MISSION_ACK, with resends.
#include "server/link/mavlink/mission_upload.hpp"

#include <algorithm>
#include <utility>

namespace agv {

void MissionUpload::start(std::vector<mavlink::MissionItemInt> items, MavlinkTarget to, double now,
                          const Send& send) {
  active_ = true;
  items_ = std::move(items);
  for (auto& it : items_) it.mission_type = options_.mission_type;
  last_sent_ = -1;
  attempts_ = 0;
  highest_requested_ = -1;
  send_last(to, now, send);
}

bool MissionUpload::ours(std::uint8_t target_system, std::uint8_t mission_type) const {
  return active_ && mission_type == options_.mission_type &&
         (target_system == 0 || target_system == options_.gcs_system_id);
}

/// MISSION_COUNT while no item was requested, else the item sent last.
void MissionUpload::send_last(MavlinkTarget to, double now, const Send& send) {
  ++attempts_;
  next_send_s_ = now + options_.timeout_s;
  if (last_sent_ < 0) {
    mavlink::MissionCount c;
    c.count = static_cast<std::uint16_t>(items_.size());
    c.target_system = to.system;
    c.target_component = to.component;
    c.mission_type = options_.mission_type;
    send(c);
  } else {
    send(items_[static_cast<std::size_t>(last_sent_)]);
  }
}

std::optional<MissionUpload::Done> MissionUpload::poll(double now, MavlinkTarget to,
                                                       const Send& send) {
  if (!active_ || now < next_send_s_) return std::nullopt;
  if (attempts_ <= options_.retries) {
    send_last(to, now, send);
    return std::nullopt;
  }
  active_ = false;
  const std::string n = std::to_string(attempts_);
  if (last_sent_ < 0)
    return Done{false, "MISSION_COUNT timed out: no MISSION_REQUEST_INT after " + n + " attempts"};
  return Done{false, "timed out after item " + std::to_string(last_sent_) +
                         ": no MISSION_REQUEST_INT or MISSION_ACK after " + n + " attempts"};
}

void MissionUpload::on_request(std::uint16_t seq, std::uint8_t target_system,
                               std::uint8_t mission_type, MavlinkTarget to, double now,
                               const Send& send) {
  if (!ours(target_system, mission_type)) return;
  if (seq >= items_.size()) return;  // not ours to answer; the vehicle times out
  last_sent_ = seq;
  attempts_ = 0;
  highest_requested_ = std::max<int>(highest_requested_, seq);
  auto& item = items_[seq];
  item.target_system = to.system;
  item.target_component = to.component;
  send_last(to, now, send);
}

std::optional<MissionUpload::Done> MissionUpload::on_ack(const mavlink::MissionAck& ack) {
  if (!ours(ack.target_system, ack.mission_type)) return std::nullopt;
  active_ = false;
  if (ack.type != mavlink::mission_result::kAccepted)
    return Done{false, "refused: " + mavlink::mission_result_name(ack.type) + " (" +
                           std::to_string(ack.type) + ")"};
  const std::size_t n = items_.size();
  if (highest_requested_ + 1 != static_cast<int>(n))
    return Done{false, "MISSION_ACK accepted after only " + std::to_string(highest_requested_ + 1) +
                           " of " + std::to_string(n) + " items were requested"};
  return Done{true, {}};
}

}  // namespace agv
