#include "sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

// Conventions fixed here (docs/algorithms.md, "World geometry"):
// - A ray whose origin is inside a shape or on its surface hits at distance 0: a lidar inside an
//   obstacle sees range 0, so VFH+ treats the sector as blocked instead of seeing through.
// - A shape with non-finite data, or a non-finite query, is treated as absent: ray casts miss and
//   clearance is +infinity. This keeps one bad obstacle from poisoning a whole scan with NaN.
// - A wall is the rectangle of width thickness_m centred on segment a–b, with flat ends at a and
//   b (not a capsule). Thickness 0, or negative, is the bare segment. A zero-length wall is the
//   point a.
// - A polygon with fewer than three vertices has no interior: it is a point or a segment.

namespace agv {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite(Vec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

bool finite_polygon(const Polygon& poly) {
  return std::all_of(poly.vertices.begin(), poly.vertices.end(), finite);
}

bool finite_wall(const Wall& w) {
  return finite(w.a) && finite(w.b) && std::isfinite(w.thickness_m);
}

/// Distance from p to segment a–b; a zero-length segment is the point a.
double segment_distance(Vec2 p, Vec2 a, Vec2 b) {
  const Vec2 ab = b - a;
  const double len2 = squared_norm(ab);
  double t = 0.0;
  if (len2 > 0.0) t = std::clamp(dot(p - a, ab) / len2, 0.0, 1.0);
  return norm(p - (a + t * ab));
}

/// First t >= 0 at which origin + t·dir meets segment p–q (dir is a unit vector).
std::optional<double> ray_segment(Vec2 origin, Vec2 dir, Vec2 p, Vec2 q) {
  const Vec2 e = q - p;
  const Vec2 op = p - origin;
  const double denom = cross(dir, e);
  // Parallel (or zero-length edge): a hit only if the segment lies on the ray's line; then the
  // nearest of its points at t >= 0.
  if (std::abs(denom) <= 1e-12 * norm(e)) {
    if (std::abs(cross(op, dir)) > 1e-12 * std::max(1.0, norm(op))) return std::nullopt;
    const double tp = dot(op, dir), tq = dot(q - origin, dir);
    if (tp < 0.0 && tq < 0.0) return std::nullopt;
    if (tp <= 0.0 || tq <= 0.0) return 0.0;  // origin lies on the segment
    return std::min(tp, tq);
  }
  const double t = cross(op, e) / denom;
  const double u = cross(op, dir) / denom;
  if (t < 0.0 || u < 0.0 || u > 1.0) return std::nullopt;
  return t;
}

/// Even-odd test; points exactly on the boundary may go either way (callers check the boundary
/// separately where it matters).
bool inside_polygon(const std::vector<Vec2>& v, Vec2 p) {
  if (v.size() < 3) return false;
  bool inside = false;
  for (std::size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
    const Vec2 a = v[i], b = v[j];
    if ((a.y > p.y) != (b.y > p.y)) {
      const double x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
      if (p.x < x) inside = !inside;
    }
  }
  return inside;
}

std::optional<double> ray_cast_polygon(const std::vector<Vec2>& v, Vec2 origin, Vec2 dir,
                                       double max_range) {
  if (v.empty()) return std::nullopt;
  if (inside_polygon(v, origin)) return 0.0;
  std::optional<double> best;
  const std::size_t n = v.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto t = ray_segment(origin, dir, v[i], v[(i + 1) % n]);
    if (t && *t <= max_range && (!best || *t < *best)) best = t;
  }
  return best;
}

double clearance_polygon(const std::vector<Vec2>& v, Vec2 p) {
  if (v.empty()) return kInf;
  double d = kInf;
  const std::size_t n = v.size();
  for (std::size_t i = 0; i < n; ++i) d = std::min(d, segment_distance(p, v[i], v[(i + 1) % n]));
  return inside_polygon(v, p) ? -d : d;
}

/// The wall as a polygon: its rectangle, or the segment (2 vertices), or the point (1 vertex).
std::vector<Vec2> wall_outline(const Wall& w) {
  const Vec2 ab = w.b - w.a;
  const double len = norm(ab);
  if (len == 0.0) return {w.a};
  if (!(w.thickness_m > 0.0)) return {w.a, w.b};
  const Vec2 n = (0.5 * w.thickness_m / len) * Vec2{-ab.y, ab.x};
  return {w.a + n, w.b + n, w.b - n, w.a - n};
}

/// Signed distance to the wall's rectangle, computed in the wall's own frame (exact box SDF).
double clearance_wall(const Wall& w, Vec2 p) {
  const Vec2 ab = w.b - w.a;
  const double len = norm(ab);
  if (len == 0.0) return norm(p - w.a);
  const Vec2 u{ab.x / len, ab.y / len};
  const Vec2 rel = p - 0.5 * (w.a + w.b);
  const double qx = std::abs(dot(rel, u)) - 0.5 * len;
  const double qy = std::abs(cross(u, rel)) - 0.5 * std::max(w.thickness_m, 0.0);
  const double outside = std::hypot(std::max(qx, 0.0), std::max(qy, 0.0));
  return outside + std::min(std::max(qx, qy), 0.0);
}

}  // namespace

std::optional<double> ray_cast_circle(Vec2 center, double radius, Vec2 origin, Vec2 dir,
                                      double max_range) {
  if (!finite(center) || !std::isfinite(radius) || radius < 0.0 || !finite(origin) ||
      !finite(dir) || std::isnan(max_range) || max_range < 0.0)
    return std::nullopt;
  const double dn = norm(dir);
  if (dn == 0.0) return std::nullopt;
  const Vec2 d{dir.x / dn, dir.y / dn};
  // |m + t·d|² = r², m = origin − centre: t² + 2bt + c = 0.
  const Vec2 m = origin - center;
  const double b = dot(m, d);
  const double c = squared_norm(m) - radius * radius;
  if (c <= 0.0) return 0.0;           // origin inside or on the circle
  if (b >= 0.0) return std::nullopt;  // outside and pointing away
  const double disc = b * b - c;
  if (disc < 0.0) return std::nullopt;
  // Near root as c / far root: no cancellation when the origin is close to the surface.
  const double t = c / (-b + std::sqrt(disc));
  if (t > max_range) return std::nullopt;
  return t;
}

std::optional<double> ray_cast(const Shape& s, Vec2 origin, Vec2 dir, double max_range) {
  if (!finite(origin) || !finite(dir) || std::isnan(max_range) || max_range < 0.0)
    return std::nullopt;
  const double dn = norm(dir);
  if (dn == 0.0) return std::nullopt;
  const Vec2 d{dir.x / dn, dir.y / dn};
  if (const auto* c = std::get_if<Circle>(&s))
    return ray_cast_circle(c->center, c->radius_m, origin, d, max_range);
  if (const auto* p = std::get_if<Polygon>(&s)) {
    if (!finite_polygon(*p)) return std::nullopt;
    return ray_cast_polygon(p->vertices, origin, d, max_range);
  }
  const auto& w = std::get<Wall>(s);
  if (!finite_wall(w)) return std::nullopt;
  return ray_cast_polygon(wall_outline(w), origin, d, max_range);
}

double clearance(const Shape& s, Vec2 p) {
  if (!finite(p)) return kInf;
  if (const auto* c = std::get_if<Circle>(&s)) {
    if (!finite(c->center) || !std::isfinite(c->radius_m) || c->radius_m < 0.0) return kInf;
    return norm(p - c->center) - c->radius_m;
  }
  if (const auto* poly = std::get_if<Polygon>(&s)) {
    if (!finite_polygon(*poly)) return kInf;
    return clearance_polygon(poly->vertices, p);
  }
  const auto& w = std::get<Wall>(s);
  if (!finite_wall(w)) return kInf;
  return clearance_wall(w, p);
}

double polygon_area(const std::vector<Vec2>& vertices) {
  if (vertices.size() < 3) return 0.0;
  double twice = 0.0;  // shoelace formula
  for (std::size_t i = 0, j = vertices.size() - 1; i < vertices.size(); j = i++)
    twice += cross(vertices[j], vertices[i]);
  return 0.5 * twice;
}

Circle bounding_circle(const Shape& s) {
  if (const auto* c = std::get_if<Circle>(&s)) return *c;
  std::vector<Vec2> pts;
  if (const auto* poly = std::get_if<Polygon>(&s)) {
    pts = poly->vertices;
  } else {
    pts = wall_outline(std::get<Wall>(s));
  }
  if (pts.empty()) return Circle{{}, 0.0};
  // Centre of the axis-aligned box, radius to the farthest vertex: encloses every vertex, hence
  // the convex hull, hence the shape.
  Vec2 lo = pts.front(), hi = pts.front();
  for (Vec2 p : pts) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
  }
  const Vec2 centre = 0.5 * (lo + hi);
  double r = 0.0;
  for (Vec2 p : pts) r = std::max(r, norm(p - centre));
  return Circle{centre, r};
}

Vec2 DynamicObstacle::position_at(double t_s) const {
  if (path.empty()) return {};
  const Vec2 start = path.front();
  if (path.size() == 1 || !std::isfinite(speed_mps) || speed_mps <= 0.0 || !std::isfinite(t_s) ||
      !std::isfinite(start_time_s) || t_s <= start_time_s)
    return start;
  // Segments of the route: the polyline, plus the closing segment back to path[0] for a loop.
  const std::size_t segments = loop ? path.size() : path.size() - 1;
  auto seg_end = [&](std::size_t k) { return path[(k + 1) % path.size()]; };
  double length = 0.0;
  for (std::size_t k = 0; k < segments; ++k) length += norm(seg_end(k) - path[k]);
  if (!(length > 0.0) || !std::isfinite(length)) return start;

  double s = speed_mps * (t_s - start_time_s);
  if (loop) {
    s = std::fmod(s, length);
  } else {
    // Ping-pong: out and back is one period of 2·length.
    s = std::fmod(s, 2.0 * length);
    if (s > length) s = 2.0 * length - s;
  }
  for (std::size_t k = 0; k < segments; ++k) {
    const Vec2 a = path[k], b = seg_end(k);
    const double len = norm(b - a);
    if (len == 0.0) continue;
    if (s <= len) return a + (s / len) * (b - a);
    s -= len;
  }
  return loop ? start : path.back();  // rounding left s a hair beyond the last segment
}

}  // namespace agv
