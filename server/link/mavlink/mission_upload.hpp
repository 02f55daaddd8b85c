#pragma once
// MissionUpload: the GCS side of the MAVLink mission protocol, upload direction, for one mission
// to one vehicle. MISSION_COUNT goes out; the vehicle asks for each item (MISSION_REQUEST_INT, or
// the deprecated MISSION_REQUEST) and ends with MISSION_ACK. The vehicle drives the item retries;
// we resend our last message (the count, or the item asked for last) every timeout while it is
// silent, and give up after 1 + retries sends of it. Pure logic: the caller passes the time and
// the function that puts a frame on the wire.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "server/link/mavlink/command_sender.hpp"
#include "server/link/mavlink/mavlink.hpp"

namespace agv {

struct MissionUploadOptions {
  double timeout_s = 1.0;  ///< [s] resend MISSION_COUNT / the last item after this silence
  int retries = 2;         ///< resends of one message after the first; then the upload fails
  std::uint8_t gcs_system_id = 255;  ///< requests and ACKs addressed to another system are not ours
  /// MAV_MISSION_TYPE of the transfer (0 mission, 1 fence): requests and ACKs of another are not
  /// ours; it is set in MISSION_COUNT and in every item.
  std::uint8_t mission_type = mavlink::mission_type::kMission;
};

class MissionUpload {
 public:
  using Send = std::function<void(const mavlink::Message&)>;
  /// How an upload ended: accepted, or why not ("refused: MAV_MISSION_NO_SPACE (4)").
  struct Done {
    bool accepted = false;
    std::string failure;
  };

  explicit MissionUpload(MissionUploadOptions options = {}) : options_(options) {}

  /// Replaces any upload in flight with `items` (seq 0..n-1, their mission_type set to ours) and
  /// sends MISSION_COUNT to `to`.
  void start(std::vector<mavlink::MissionItemInt> items, MavlinkTarget to, double now,
             const Send& send);
  /// Forgets the upload in flight: no more sends, no outcome.
  void cancel() { active_ = false; }
  bool active() const { return active_; }
  std::size_t size() const { return items_.size(); }

  /// When our last message went unanswered for a timeout: resend it, or fail after 1 + retries.
  std::optional<Done> poll(double now, MavlinkTarget to, const Send& send);
  /// A MISSION_REQUEST(_INT): the item goes to `to`, a repeated request too (our item was lost).
  /// Requests of another mission type, for another system or beyond the mission are ignored.
  void on_request(std::uint16_t seq, std::uint8_t target_system, std::uint8_t mission_type,
                  MavlinkTarget to, double now, const Send& send);
  /// A MISSION_ACK ends the upload: accepted only when every item was asked for.
  std::optional<Done> on_ack(const mavlink::MissionAck& ack);

 private:
  bool ours(std::uint8_t target_system, std::uint8_t mission_type) const;
  void send_last(MavlinkTarget to, double now, const Send& send);

  MissionUploadOptions options_;
  bool active_ = false;
  std::vector<mavlink::MissionItemInt> items_;
  int last_sent_ = -1;          ///< -1 = MISSION_COUNT, else the seq of the item sent last
  int attempts_ = 0;            ///< sends of last_sent_ without an answer
  double next_send_s_ = 0;      ///< a poll at or after this resends or fails
  int highest_requested_ = -1;  ///< the highest seq the vehicle asked for
};

}  // namespace agv
