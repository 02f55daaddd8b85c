// Zone geometry (control/zones.hpp): distances to polygon edges and circles, the even-odd
// inside test, segment–segment distance and intersection, and the validity checks.
#include "control/zones.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace agv {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(Vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }

/// Distance from p to the segment a–b.
double point_segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double len2 = squared_norm(ab);
  const double t = len2 > 0.0 ? std::clamp(dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
  return norm(p - (a + t * ab));
}

/// Orientation of c against the line a→b: +1 left, -1 right, 0 on it.
int orientation(Vec2 a, Vec2 b, Vec2 c) {
  const double v = cross(b - a, c - a);
  return (v > 0.0) - (v < 0.0);
}

/// c lies on the segment a–b, given that the three are collinear.
bool on_segment(Vec2 a, Vec2 b, Vec2 c) {
  return std::min(a.x, b.x) <= c.x && c.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= c.y &&
         c.y <= std::max(a.y, b.y);
}

/// The closed segments p1–p2 and q1–q2 share at least one point.
bool segments_intersect(Vec2 p1, Vec2 p2, Vec2 q1, Vec2 q2) {
  const int o1 = orientation(p1, p2, q1), o2 = orientation(p1, p2, q2);
  const int o3 = orientation(q1, q2, p1), o4 = orientation(q1, q2, p2);
  if (o1 != o2 && o3 != o4) return true;
  return (o1 == 0 && on_segment(p1, p2, q1)) || (o2 == 0 && on_segment(p1, p2, q2)) ||
         (o3 == 0 && on_segment(q1, q2, p1)) || (o4 == 0 && on_segment(q1, q2, p2));
}

double segment_segment_distance(Vec2 p1, Vec2 p2, Vec2 q1, Vec2 q2) {
  if (segments_intersect(p1, p2, q1, q2)) return 0.0;
  return std::min({point_segment_distance(p1, q1, q2), point_segment_distance(p2, q1, q2),
                   point_segment_distance(q1, p1, p2), point_segment_distance(q2, p1, p2)});
}

/// Even-odd rule: a horizontal ray from p to +x crosses the boundary an odd number of times.
bool polygon_contains(const std::vector<Vec2>& v, Vec2 p) {
  bool inside = false;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
    if ((v[i].y > p.y) != (v[j].y > p.y) &&
        p.x < (v[j].x - v[i].x) * (p.y - v[i].y) / (v[j].y - v[i].y) + v[i].x)
      inside = !inside;
  }
  return inside;
}

double polygon_boundary_distance(const std::vector<Vec2>& v, Vec2 p) {
  double best = kInf;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++)
    best = std::min(best, point_segment_distance(p, v[j], v[i]));
  return best;
}

double signed_area(const std::vector<Vec2>& v) {
  double twice = 0.0;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) twice += cross(v[j], v[i]);
  return 0.5 * twice;
}

/// Two edges of the polygon that cross or touch, other than neighbours at their shared vertex;
/// the index of the later edge's start vertex, or -1.
int first_self_intersection(const std::vector<Vec2>& v) {
  const std::size_t n = v.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2 a = v[i], b = v[(i + 1) % n];
    for (std::size_t k = i + 1; k < n; ++k) {
      const bool next = k == i + 1, wraps = i == 0 && k == n - 1;
      const Vec2 c = v[k], d = v[(k + 1) % n];
      if (next || wraps) {
        // Neighbours share one vertex; they may not overlap along a line beyond it.
        const Vec2 shared = next ? b : a;
        const Vec2 far_this = next ? a : b, far_other = next ? d : c;
        if (orientation(shared, far_this, far_other) == 0 &&
            dot(far_this - shared, far_other - shared) > 0.0)
          return static_cast<int>(k);
        continue;
      }
      if (segments_intersect(a, b, c, d)) return static_cast<int>(k);
    }
  }
  return -1;
}

void validate_polygon(const ZonePolygon& poly, std::vector<ZoneProblem>& out) {
  const std::vector<Vec2>& v = poly.vertices;
  if (v.size() < 3 || v.size() > kMaxZoneVertices) {
    out.push_back({"/shape/vertices", "a polygon needs 3.." + std::to_string(kMaxZoneVertices) +
                                          " vertices, got " + std::to_string(v.size())});
    return;
  }
  bool all_finite = true;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (!finite(v[i])) {
      out.push_back({"/shape/vertices/" + std::to_string(i), "coordinates must be finite"});
      all_finite = false;
    }
  if (!all_finite) return;
  if (!(std::abs(signed_area(v)) > 0.0)) {
    out.push_back({"/shape/vertices", "the polygon has no area (all vertices on one line)"});
    return;
  }
  if (const int k = first_self_intersection(v); k >= 0)
    out.push_back({"/shape/vertices/" + std::to_string(k),
                   "the edge from this vertex crosses or touches another edge (the polygon must "
                   "be simple)"});
}

}  // namespace

std::vector<ZoneProblem> validate_zone(const Zone& z) {
  std::vector<ZoneProblem> out;
  if (z.name.empty() || z.name.size() > kMaxZoneNameLength)
    out.push_back(
        {"/name", "must be 1.." + std::to_string(kMaxZoneNameLength) + " characters long"});
  if (const auto* c = std::get_if<ZoneCircle>(&z.shape)) {
    if (!finite(c->center)) out.push_back({"/shape/center", "coordinates must be finite"});
    if (!(std::isfinite(c->radius_m) && c->radius_m > 0.0))
      out.push_back({"/shape/radius_m", "must be a finite number > 0"});
  } else {
    validate_polygon(std::get<ZonePolygon>(z.shape), out);
  }
  if (z.kind == ZoneKind::slow && !(std::isfinite(z.speed_limit_mps) && z.speed_limit_mps >= 0.0))
    out.push_back({"/speed_limit_mps", "must be a finite number >= 0"});
  return out;
}

double zone_signed_distance(const Zone& z, Vec2 p) {
  if (const auto* c = std::get_if<ZoneCircle>(&z.shape)) return norm(p - c->center) - c->radius_m;
  const std::vector<Vec2>& v = std::get<ZonePolygon>(z.shape).vertices;
  if (v.size() < 3) return kInf;
  const double d = polygon_boundary_distance(v, p);
  return polygon_contains(v, p) ? -d : d;
}

bool zone_contains(const Zone& z, Vec2 p, double inflation_m) {
  return zone_signed_distance(z, p) < inflation_m;
}

bool segment_crosses_zone(const Zone& z, Vec2 a, Vec2 b, double inflation_m) {
  if (zone_contains(z, a, inflation_m) || zone_contains(z, b, inflation_m)) return true;
  if (const auto* c = std::get_if<ZoneCircle>(&z.shape))
    return point_segment_distance(c->center, a, b) < c->radius_m + inflation_m;
  // Both ends are outside: the segment overlaps the inflated polygon only near an edge.
  const std::vector<Vec2>& v = std::get<ZonePolygon>(z.shape).vertices;
  if (v.size() < 3) return false;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++)
    if (segment_segment_distance(a, b, v[j], v[i]) < inflation_m ||
        segments_intersect(a, b, v[j], v[i]))
      return true;
  return false;
}

std::optional<double> zone_ray_cast(const Zone& z, Vec2 origin, Vec2 dir, double max_range) {
  if (!(zone_signed_distance(z, origin) > 0.0)) return 0.0;
  double best = kInf;
  if (const auto* c = std::get_if<ZoneCircle>(&z.shape)) {
    const Vec2 m = origin - c->center;
    const double b = dot(m, dir);
    const double disc = b * b - (squared_norm(m) - c->radius_m * c->radius_m);
    if (b < 0.0 && disc >= 0.0) best = -b - std::sqrt(disc);
  } else {
    const std::vector<Vec2>& v = std::get<ZonePolygon>(z.shape).vertices;
    for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
      // origin + t·dir = v[j] + s·(v[i] − v[j]), 0 <= s <= 1, t >= 0.
      const Vec2 e = v[i] - v[j];
      const double den = cross(dir, e);
      if (den == 0.0) continue;
      const Vec2 w = v[j] - origin;
      const double t = cross(w, e) / den, s = cross(w, dir) / den;
      if (t >= 0.0 && s >= 0.0 && s <= 1.0) best = std::min(best, t);
    }
  }
  if (best <= max_range) return best;
  return std::nullopt;
}

const Zone* slow_zone_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m) {
  const Zone* best = nullptr;
  for (const Zone& z : zones)
    if (z.kind == ZoneKind::slow && zone_contains(z, p, inflation_m) &&
        (best == nullptr || z.speed_limit_mps < best->speed_limit_mps))
      best = &z;
  return best;
}

std::optional<double> speed_limit_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m) {
  const Zone* z = slow_zone_at(zones, p, inflation_m);
  if (z == nullptr) return std::nullopt;
  return z->speed_limit_mps;
}

std::optional<double> slow_zone_cap(const std::vector<Zone>& zones, Vec2 p, double inflation_m,
                                    double speed_mps, double decel_mps2) {
  std::optional<double> limit;
  for (const Zone& z : zones) {
    if (z.kind != ZoneKind::slow) continue;
    const double v = std::abs(speed_mps), l = z.speed_limit_mps;
    const double braking = decel_mps2 > 0.0 && v > l ? (v * v - l * l) / (2.0 * decel_mps2) : 0.0;
    if (zone_contains(z, p, inflation_m + braking)) limit = std::min(limit.value_or(kInf), l);
  }
  return limit;
}

Twist cap_speed(Twist cmd, std::optional<double> limit_mps) {
  if (!limit_mps || !(std::abs(cmd.v_mps) > *limit_mps)) return cmd;
  const double f = *limit_mps / std::abs(cmd.v_mps);
  return {cmd.v_mps * f, cmd.omega_radps * f};
}

const Zone* keep_out_at(const std::vector<Zone>& zones, Vec2 p, double inflation_m) {
  for (const Zone& z : zones)
    if (z.kind == ZoneKind::keep_out && zone_contains(z, p, inflation_m)) return &z;
  return nullptr;
}

std::vector<SiteCell> burn_keep_out_zones(const SiteGridView& grid,
                                          const std::vector<Zone>& zones) {
  std::vector<SiteCell> cells(grid.cells.begin(), grid.cells.end());
  const double half_diagonal = 0.5 * std::sqrt(2.0) * grid.resolution_m;
  for (const Zone& z : zones) {
    if (z.kind != ZoneKind::keep_out) continue;
    // Only the cells under the zone's bounding box (inflated) are tested.
    double lo_x = kInf, lo_y = kInf, hi_x = -kInf, hi_y = -kInf;
    auto extend = [&](Vec2 p, double r) {
      lo_x = std::min(lo_x, p.x - r), lo_y = std::min(lo_y, p.y - r);
      hi_x = std::max(hi_x, p.x + r), hi_y = std::max(hi_y, p.y + r);
    };
    if (const auto* c = std::get_if<ZoneCircle>(&z.shape))
      extend(c->center, c->radius_m + half_diagonal);
    else
      for (const Vec2& v : std::get<ZonePolygon>(z.shape).vertices) extend(v, half_diagonal);
    auto cell_range = [&](double lo, double hi, double origin, int size) {
      const double a = std::floor((lo - origin) / grid.resolution_m);
      const double b = std::floor((hi - origin) / grid.resolution_m);
      return std::pair{static_cast<int>(std::clamp(a, 0.0, static_cast<double>(size))),
                       static_cast<int>(std::clamp(b + 1.0, 0.0, static_cast<double>(size)))};
    };
    const auto [x0, x1] = cell_range(lo_x, hi_x, grid.origin_m.x, grid.width);
    const auto [y0, y1] = cell_range(lo_y, hi_y, grid.origin_m.y, grid.height);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const Vec2 centre = grid.origin_m + grid.resolution_m * Vec2{x + 0.5, y + 0.5};
        if (zone_contains(z, centre, half_diagonal))
          cells[static_cast<std::size_t>(y) * static_cast<std::size_t>(grid.width) +
                static_cast<std::size_t>(x)] = SiteCell::occupied;
      }
  }
  return cells;
}

}  // namespace agv
