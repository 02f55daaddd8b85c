#pragma once
// The live station in the Foxglove WebSocket protocol (subprotocol "foxglove.websocket.v1"),
// without sockets: which channels a published Snapshot offers (LiveCatalog), the messages of one
// snapshot (live_messages), one client's subscriptions and the replies to what it sends
// (LiveClient, live_client.hpp), and the frames of the protocol. server/http/foxglove_server.cpp
// carries these over Beast. The protocol and the topics: docs/foxglove.md.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "server/foxglove/live_client.hpp"
#include "server/foxglove/topics.hpp"
#include "server/runs/event_log.hpp"
#include "server/runs/snapshot.hpp"

namespace agv::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";
/// The world of the channels every world shares (/tf, /scene, /grid, /events).
inline constexpr std::string_view kEveryWorld = "*";

struct LiveChannel {
  std::uint32_t id = 0;
  std::string topic;
  SchemaKind schema = SchemaKind::pose_in_frame;
  std::string world;  ///< run id of the world it belongs to ("" = idle; "*" = every world)
};

/// The channels of the live station. /tf, /scene, /grid and /events always exist; each world a
/// snapshot shows (an active run, the run that ended last, or the idle scenario) has a pose, a
/// state and a scan channel per vehicle, which come when the world appears and go when it goes.
/// Channel ids are never reused within a server's life.
class LiveCatalog {
 public:
  LiveCatalog();
  struct Delta {
    std::vector<LiveChannel> added;
    std::vector<std::uint32_t> removed;
    bool empty() const { return added.empty() && removed.empty(); }
  };
  /// Brings the channels in line with the snapshot's worlds.
  Delta update(const Snapshot& s);
  std::vector<LiveChannel> all() const;
  std::optional<LiveChannel> find(std::uint32_t id) const;
  /// The channel of (world, topic), if it exists.
  std::optional<std::uint32_t> id_of(const std::string& world, const std::string& topic) const;

 private:
  std::uint32_t add(const std::string& world, std::string topic, SchemaKind schema);
  std::map<std::uint32_t, LiveChannel> by_id_;
  std::map<std::pair<std::string, std::string>, std::uint32_t> by_key_;
  std::uint32_t next_id_ = 1;
};

/// One message of a channel; its payload is shared by every client that sends it.
struct LiveMessage {
  std::uint32_t channel_id = 0;
  std::uint64_t t_ns = 0;  ///< the snapshot's publish time (unix ns)
  std::shared_ptr<const std::string> payload;
};

/// What the scene draws of a world (its obstacles and its mission's route), by the world's run
/// id ("" = the idle scenario) and scenario name; nullptr = nothing known.
using SceneLookup =
    std::function<const WorldScene*(const std::string& run_id, const std::string& scenario)>;

/// The messages of one snapshot: /tf, /scene (formation), and per vehicle pose, state and scan.
/// `with_world` adds the static scene (obstacles, vehicle bodies: sent when the worlds change),
/// `with_grid` the occupancy grid (sent when its revision changes).
std::vector<LiveMessage> live_messages(const Snapshot& s, const LiveCatalog& catalog,
                                       const SceneLookup& scenes, bool with_world, bool with_grid);
/// The /events messages of live events.
std::vector<LiveMessage> event_messages(const std::vector<LiveEvent>& events,
                                        const LiveCatalog& catalog);

/// Protocol frames.
std::string server_info_json(std::string_view name, std::string_view session_id);
std::string advertise_json(const std::vector<LiveChannel>& channels);
std::string unadvertise_json(const std::vector<std::uint32_t>& ids);

}  // namespace agv::foxglove
