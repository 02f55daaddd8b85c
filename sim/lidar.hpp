#pragma once
// A 2D lidar: beams over 360° in the robot frame, ray-cast against the world's static and dynamic
// obstacles, its site map's occupied cells, the boundaries of its keep-out zones (virtual returns:
// docs/zones.md) and the other vehicles. A beam with no return within
// range is NaN.
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "control/geometry.hpp"
#include "sim/map_geometry.hpp"
#include "sim/scenario.hpp"
#include "sim/world.hpp"

namespace agv {

/// What a beam hit.
enum class BeamHit : std::uint8_t { none = 0, obstacle = 1, vehicle = 2 };

struct LidarScan {
  std::vector<double> ranges;              ///< metres; NaN = no return
  std::vector<BeamHit> hit;                ///< what each beam hit
  std::vector<double> vfh_ranges;          ///< ranges with returns on fleet vehicles removed (NaN)
  std::vector<std::uint8_t> vehicle_mask;  ///< 1 where the beam hit a fleet vehicle
};

/// A disc the lidar can see (dynamic obstacle or vehicle) at this instant.
struct Disc {
  Vec2 center{};
  double radius_m = 0.0;
};

class Lidar {
 public:
  explicit Lidar(const LidarParams& p);
  const std::vector<double>& angles() const { return angles_; }  ///< robot frame, [-pi, pi)
  /// Scans from `pose`. `statics` are indices into world.obstacles worth testing (culled by the
  /// caller), `moving` the dynamic obstacles' discs, `vehicles` the other vehicles' discs; the
  /// world's map, if any, is traversed cell by cell along every beam (ray_cast_map).
  /// `noise` gives standard-normal samples when noise is enabled.
  template <class Noise>
  void scan(const Pose2& pose, const World& world, std::span<const std::size_t> statics,
            std::span<const Disc> moving, std::span<const Disc> vehicles, Noise&& noise,
            LidarScan& out) const;

 private:
  LidarParams p_;
  std::vector<double> angles_;
  std::vector<double> cos_, sin_;
};

/// True when the lidar at `origin` returns zone `z` as an obstacle: a keep-out zone the origin
/// is outside of. From inside, the zone is not seen, so that a vehicle that got in can drive out
/// (the breach is the station's alarm, docs/zones.md).
inline bool zone_seen(const Zone& z, Vec2 origin) {
  return z.kind == ZoneKind::keep_out && zone_signed_distance(z, origin) > 0.0;
}

/// Ray (unit `dir`) against a disc, the lidar's hot path: lowers `best` and returns true when
/// the disc is hit closer than `best`. Same result as ray_cast_circle for a unit direction, with
/// the quick rejections first (most beams miss most discs). Origin inside → range 0.
inline bool disc_hit(Vec2 center, double radius, Vec2 origin, Vec2 dir, double& best) {
  const Vec2 m = origin - center;
  const double b = dot(m, dir);
  const double c = squared_norm(m) - radius * radius;
  if (c <= 0.0) {
    best = 0.0;
    return true;
  }
  if (b >= 0.0) return false;
  const double disc = b * b - c;
  if (disc < 0.0) return false;
  const double t = c / (-b + std::sqrt(disc));
  if (!(t < best)) return false;
  best = t;
  return true;
}

template <class Noise>
void Lidar::scan(const Pose2& pose, const World& world, std::span<const std::size_t> statics,
                 std::span<const Disc> moving, std::span<const Disc> vehicles, Noise&& noise,
                 LidarScan& out) const {
  const std::size_t n = angles_.size();
  out.ranges.assign(n, 0.0);
  out.hit.assign(n, BeamHit::none);
  out.vfh_ranges.assign(n, 0.0);
  out.vehicle_mask.assign(n, 0);
  const Vec2 o = pose.position();
  const double c0 = std::cos(pose.theta), s0 = std::sin(pose.theta);
  const double max_r = p_.range_max_m;
  const SiteMap* const map = world.map.get();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec2 dir{c0 * cos_[k] - s0 * sin_[k], s0 * cos_[k] + c0 * sin_[k]};
    double best = max_r;
    BeamHit what = BeamHit::none;
    for (std::size_t idx : statics) {
      const Shape& shape = world.obstacles[idx].shape;
      if (const auto* c = std::get_if<Circle>(&shape)) {
        if (disc_hit(c->center, c->radius_m, o, dir, best)) what = BeamHit::obstacle;
      } else if (auto d = ray_cast(shape, o, dir, best); d && *d < best) {
        best = *d;
        what = BeamHit::obstacle;
      }
    }
    if (map != nullptr) {
      if (const auto d = ray_cast_map(*map, o, dir, best); d && *d < best) {
        best = *d;
        what = BeamHit::obstacle;
      }
    }
    for (std::size_t z = 0; z < world.zones.size(); ++z) {
      if (!zone_seen(world.zones[z], o)) continue;
      if (const auto d = zone_ray_cast(world.zones[z], o, dir, best); d && *d < best) {
        best = *d;
        what = BeamHit::obstacle;
      }
    }
    for (const Disc& m : moving)
      if (disc_hit(m.center, m.radius_m, o, dir, best)) what = BeamHit::obstacle;
    for (const Disc& v : vehicles)
      if (disc_hit(v.center, v.radius_m, o, dir, best)) what = BeamHit::vehicle;
    double r = std::numeric_limits<double>::quiet_NaN();
    if (what != BeamHit::none) {
      r = best;
      if (p_.noise_stddev_m > 0.0) r += p_.noise_stddev_m * noise();
      if (r < p_.range_min_m || r > max_r) {
        r = std::numeric_limits<double>::quiet_NaN();
        what = BeamHit::none;
      }
    }
    out.ranges[k] = r;
    out.hit[k] = what;
    out.vehicle_mask[k] = what == BeamHit::vehicle ? 1 : 0;
    out.vfh_ranges[k] = what == BeamHit::vehicle ? std::numeric_limits<double>::quiet_NaN() : r;
  }
}

}  // namespace agv
