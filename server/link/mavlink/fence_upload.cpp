// FenceUpload: keep-out zones → fence items from the EKF origin → MISSION_COUNT (FENCE) → ACK.
#include "server/link/mavlink/fence_upload.hpp"

#include <utility>

namespace agv {

namespace mavlink {

namespace {
constexpr std::size_t kMaxFenceItems = 60000;  // seq is 16 bits

/// One fence item at ENU point `p`, or nullopt when it cannot be placed from `origin`.
std::optional<MissionItemInt> fence_item(std::uint16_t command, float param1, Vec2 p,
                                         const GeoOrigin& origin) {
  const auto g = enu_to_global_e7(origin, p.x, p.y);
  if (!g) return std::nullopt;
  MissionItemInt it;
  it.command = command;
  it.param1 = param1;
  it.x = g->lat_e7;
  it.y = g->lon_e7;
  it.frame = frame::kGlobal;
  it.mission_type = mission_type::kFence;
  return it;
}
}  // namespace

std::vector<MissionItemInt> fence_items(const std::vector<Zone>& zones, const GeoOrigin& origin,
                                        std::uint8_t target_system, std::uint8_t target_component,
                                        std::string* error) {
  auto fail = [&](std::string why) {
    if (error) *error = std::move(why);
    return std::vector<MissionItemInt>{};
  };
  if (!valid_origin(origin))
    return fail("the EKF origin is not a valid latitude / longitude (" + origin_text(origin) + ")");
  std::vector<MissionItemInt> items;
  auto add = [&](std::uint16_t command, float param1, Vec2 p) {
    auto it = fence_item(command, param1, p, origin);
    if (it) items.push_back(*it);
    return it.has_value();
  };
  for (const Zone& z : zones) {
    if (z.kind != ZoneKind::keep_out) continue;
    bool placed = true;
    if (const auto* poly = std::get_if<ZonePolygon>(&z.shape)) {
      const auto n = static_cast<float>(poly->vertices.size());
      for (const Vec2& v : poly->vertices)
        placed = placed && add(cmd::kNavFencePolygonVertexExclusion, n, v);
    } else {
      const auto& c = std::get<ZoneCircle>(z.shape);
      placed = add(cmd::kNavFenceCircleExclusion, static_cast<float>(c.radius_m), c.center);
    }
    if (!placed)
      return fail("keep-out zone '" + z.name +
                  "' is not finite, beyond 100 km of the EKF origin or beyond a pole");
  }
  if (items.empty()) return fail("no keep-out zone (slow zones are not fences)");
  if (items.size() > kMaxFenceItems) return fail("too many fence items (seq is 16 bits)");
  for (std::size_t i = 0; i < items.size(); ++i) {
    items[i].seq = static_cast<std::uint16_t>(i);
    items[i].target_system = target_system;
    items[i].target_component = target_component;
  }
  return items;
}

std::optional<Vec3> fence_item_enu(const MissionItemInt& item, const GeoOrigin& origin) {
  if (item.command != cmd::kNavFencePolygonVertexExclusion &&
      item.command != cmd::kNavFenceCircleExclusion)
    return std::nullopt;
  return global_e7_to_enu(origin, item.x, item.y);
}

}  // namespace mavlink

namespace ml = mavlink;

namespace {
constexpr std::uint16_t kCmdRequestMessage = 512;  // MAV_CMD_REQUEST_MESSAGE, param1 = message id

MissionUploadOptions fence_type(MissionUploadOptions o) {
  o.mission_type = ml::mission_type::kFence;
  return o;
}
}  // namespace

FenceUpload::FenceUpload(MissionUploadOptions upload, CommandSenderOptions origin_request)
    : upload_(fence_type(upload)), origin_request_(origin_request) {}

void FenceUpload::set(FenceState state, std::string detail) {
  status_ = {state, std::move(detail)};
  changed_ = true;
}

void FenceUpload::start(const std::vector<Zone>& zones, const std::optional<ml::GeoOrigin>& origin,
                        const std::optional<ml::GeoOrigin>& configured, MavlinkTarget to,
                        double now, const Send& send) {
  upload_.cancel();
  origin_request_.cancel();
  zones_ = zones;
  configured_ = configured;
  std::string err;
  // Whatever cannot go up at any origin (no keep-out zone, a point beyond 100 km) is said now,
  // not after the wait: the offsets are in metres, so the origin (0°, 0°) tells.
  if (ml::fence_items(zones_, origin.value_or(ml::GeoOrigin{}), to.system, to.component, &err)
          .empty()) {
    set(FenceState::failed, "fence not uploaded: " + err);
    return;
  }
  if (origin) {
    upload(*origin, to, now, send);
    return;
  }
  ml::CommandLong rq;
  rq.command = kCmdRequestMessage;
  rq.param[0] = static_cast<float>(ml::msgid::kGpsGlobalOrigin);
  origin_request_.start(rq);
  set(FenceState::uploading, "fence waiting for the EKF origin (GPS_GLOBAL_ORIGIN)");
  poll(now, to, send);
}

void FenceUpload::upload(const ml::GeoOrigin& origin, MavlinkTarget to, double now,
                         const Send& send) {
  std::string err;
  auto items = ml::fence_items(zones_, origin, to.system, to.component, &err);
  if (items.empty()) {
    set(FenceState::failed, "fence not uploaded: " + err);
    return;
  }
  set(FenceState::uploading, "uploading fence (" + std::to_string(items.size()) + " items)");
  upload_.start(std::move(items), to, now, send);
}

void FenceUpload::on_origin(const ml::GeoOrigin& origin, MavlinkTarget to, double now,
                            const Send& send) {
  if (!origin_request_.active() || !ml::valid_origin(origin)) return;
  origin_request_.cancel();
  upload(origin, to, now, send);
}

void FenceUpload::on_request(std::uint16_t seq, std::uint8_t target_system,
                             std::uint8_t mission_type, MavlinkTarget to, double now,
                             const Send& send) {
  upload_.on_request(seq, target_system, mission_type, to, now, send);
}

void FenceUpload::on_ack(const ml::MissionAck& ack) {
  const auto done = upload_.on_ack(ack);
  if (!done) return;
  if (done->accepted)
    set(FenceState::uploaded, "fence uploaded (" + std::to_string(upload_.size()) + " items)");
  else
    set(FenceState::failed, "fence upload failed: " + done->failure);
}

void FenceUpload::poll(double now, MavlinkTarget to, const Send& send) {
  auto out = [&](const ml::CommandLong& rq) {
    if (configured_) {
      ml::SetGpsGlobalOrigin s;
      s.latitude = configured_->lat_e7;
      s.longitude = configured_->lon_e7;
      s.altitude = configured_->alt_mm;
      s.target_system = to.system;
      send(s);
    }
    send(rq);
  };
  if (const auto done = origin_request_.poll(now, to, out))
    set(FenceState::failed, "fence upload failed: no EKF origin: no GPS_GLOBAL_ORIGIN after " +
                                std::to_string(done->attempts) +
                                " MAV_CMD_REQUEST_MESSAGE attempts");
  if (const auto done = upload_.poll(now, to, send))
    set(FenceState::failed, "fence upload failed: " + done->failure);
}

}  // namespace agv
