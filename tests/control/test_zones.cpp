// Zone geometry (control/zones.hpp) against answers worked out by hand: a 2 m square and a circle
// of radius 1 at known points, segments past them, inflated by a body radius.
#include "control/zones.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace agv {
namespace {

/// The square [0, 2] × [0, 2], counter-clockwise.
Zone square() {
  Zone z;
  z.name = "square";
  z.shape = ZonePolygon{{{0, 0}, {2, 0}, {2, 2}, {0, 2}}};
  return z;
}

Zone circle() {
  Zone z;
  z.name = "disc";
  z.shape = ZoneCircle{{5, 5}, 1.0};
  return z;
}

TEST(Zones, SignedDistanceOfSquare) {
  const Zone z = square();
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {1, 1}), -1.0);    // centre: 1 m from every edge
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {1, 0.5}), -0.5);  // nearest edge y = 0
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {3, 1}), 1.0);     // right of x = 2
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {5, 6}), 5.0);     // 3-4-5 from the corner (2, 2)
}

TEST(Zones, SignedDistanceOfCircle) {
  const Zone z = circle();
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {5, 5}), -1.0);
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {8, 9}), 4.0);  // 5 from the centre
}

TEST(Zones, InsideWithInflation) {
  const Zone z = square();
  EXPECT_TRUE(zone_contains(z, {1, 1}));
  EXPECT_FALSE(zone_contains(z, {2.1, 1}));
  // A body of radius 0.15 at 0.1 m from the edge overlaps it; at 0.2 m it does not.
  EXPECT_TRUE(zone_contains(z, {2.1, 1}, 0.15));
  EXPECT_FALSE(zone_contains(z, {2.2, 1}, 0.15));
  // Touching is not inside.
  EXPECT_FALSE(zone_contains(z, {2.5, 1}, 0.5));
  const Zone c = circle();
  EXPECT_TRUE(zone_contains(c, {6.4, 5}, 0.5));
  EXPECT_FALSE(zone_contains(c, {6.6, 5}, 0.5));
}

TEST(Zones, ConcavePolygonExcludesItsNotch) {
  // A "U": the notch [1, 2] × [1, 3] is outside.
  Zone z;
  z.name = "u";
  z.shape = ZonePolygon{{{0, 0}, {3, 0}, {3, 3}, {2, 3}, {2, 1}, {1, 1}, {1, 3}, {0, 3}}};
  EXPECT_TRUE(validate_zone(z).empty());
  EXPECT_FALSE(zone_contains(z, {1.5, 2}));
  EXPECT_DOUBLE_EQ(zone_signed_distance(z, {1.5, 2}), 0.5);
  EXPECT_TRUE(zone_contains(z, {0.5, 2}));
  EXPECT_TRUE(zone_contains(z, {1.5, 2}, 0.6));
}

TEST(Zones, SegmentCrossing) {
  const Zone z = square();
  // Straight through the middle, both ends outside.
  EXPECT_TRUE(segment_crosses_zone(z, {-1, 1}, {3, 1}));
  // Above it at y = 2.3: clear, but a body of radius 0.4 reaches down to y = 1.9.
  EXPECT_FALSE(segment_crosses_zone(z, {-1, 2.3}, {3, 2.3}));
  EXPECT_TRUE(segment_crosses_zone(z, {-1, 2.3}, {3, 2.3}, 0.4));
  EXPECT_FALSE(segment_crosses_zone(z, {-1, 2.3}, {3, 2.3}, 0.2));
  // Ending inside.
  EXPECT_TRUE(segment_crosses_zone(z, {-1, 1}, {1, 1}));
  // Past the corner (2, 2) diagonally: the closest point is √2/2 · 1 ≈ 0.707 away.
  EXPECT_FALSE(segment_crosses_zone(z, {3, 2}, {2, 3}, 0.7));
  EXPECT_TRUE(segment_crosses_zone(z, {3, 2}, {2, 3}, 0.71));
  const Zone c = circle();
  EXPECT_TRUE(segment_crosses_zone(c, {0, 5}, {10, 5}));
  EXPECT_FALSE(segment_crosses_zone(c, {0, 6.5}, {10, 6.5}, 0.4));
  EXPECT_TRUE(segment_crosses_zone(c, {0, 6.5}, {10, 6.5}, 0.6));
  // A segment that stops short of the circle.
  EXPECT_FALSE(segment_crosses_zone(c, {0, 5}, {3.5, 5}, 0.4));
}

TEST(Zones, RayCast) {
  const Zone z = square();
  const auto d = zone_ray_cast(z, {-1, 1}, {1, 0}, 10.0);
  ASSERT_TRUE(d.has_value());
  EXPECT_DOUBLE_EQ(*d, 1.0);
  EXPECT_FALSE(zone_ray_cast(z, {-1, 1}, {-1, 0}, 10.0).has_value());  // facing away
  EXPECT_FALSE(zone_ray_cast(z, {-1, 1}, {1, 0}, 0.5).has_value());    // out of range
  EXPECT_EQ(zone_ray_cast(z, {1, 1}, {1, 0}, 10.0), 0.0);              // from inside
  const Zone c = circle();
  const auto dc = zone_ray_cast(c, {0, 5}, {1, 0}, 10.0);
  ASSERT_TRUE(dc.has_value());
  EXPECT_DOUBLE_EQ(*dc, 4.0);
}

TEST(Zones, SpeedLimitAndKeepOutLookup) {
  Zone slow = square();
  slow.kind = ZoneKind::slow;
  slow.speed_limit_mps = 0.4;
  Zone slower = circle();
  slower.kind = ZoneKind::slow;
  slower.speed_limit_mps = 0.2;
  slower.shape = ZoneCircle{{2, 1}, 0.5};
  const std::vector<Zone> zones{slow, slower, circle()};
  EXPECT_EQ(speed_limit_at(zones, {0.5, 1}, 0.1), 0.4);
  EXPECT_EQ(speed_limit_at(zones, {1.8, 1}, 0.1), 0.2);  // in both: the smaller
  EXPECT_FALSE(speed_limit_at(zones, {9, 9}, 0.1).has_value());
  EXPECT_EQ(keep_out_at(zones, {5.5, 5}, 0.1), &zones[2]);
  EXPECT_EQ(keep_out_at(zones, {1, 1}, 0.1), nullptr);  // slow zones are not keep-out
}

TEST(Zones, SlowZoneCapStartsAtTheBrakingDistance) {
  Zone slow = square();
  slow.kind = ZoneKind::slow;
  slow.speed_limit_mps = 0.2;
  const std::vector<Zone> zones{slow};
  // At 1 m/s braking at 2 m/s² to 0.2 m/s takes (1 − 0.04) / 4 = 0.24 m; body radius 0.1.
  EXPECT_EQ(slow_zone_cap(zones, {2.3, 1}, 0.1, 1.0, 2.0), 0.2);            // 0.3 < 0.34
  EXPECT_FALSE(slow_zone_cap(zones, {2.4, 1}, 0.1, 1.0, 2.0).has_value());  // 0.4 > 0.34
  EXPECT_FALSE(slow_zone_cap(zones, {2.3, 1}, 0.1, 1.0, 0.0).has_value());  // no braking room
  EXPECT_EQ(slow_zone_cap(zones, {2.05, 1}, 0.1, 0.1, 2.0), 0.2);           // inside at any speed
}

TEST(Zones, CapSpeedKeepsTheCurvature) {
  const Twist t = cap_speed({1.0, 0.5}, 0.25);
  EXPECT_DOUBLE_EQ(t.v_mps, 0.25);
  EXPECT_DOUBLE_EQ(t.omega_radps, 0.125);
  const Twist back = cap_speed({-0.5, 1.0}, 0.25);
  EXPECT_DOUBLE_EQ(back.v_mps, -0.25);
  EXPECT_DOUBLE_EQ(back.omega_radps, 0.5);
  EXPECT_EQ(cap_speed({0.1, 2.0}, 0.25), (Twist{0.1, 2.0}));
  EXPECT_EQ(cap_speed({1.0, 2.0}, std::nullopt), (Twist{1.0, 2.0}));
}

TEST(Zones, BurnMarksTheCellsUnderKeepOutZones) {
  // A 10 × 10 grid of 1 m cells; zone [2.1, 3.9]² plus a slow zone that stays free. A cell is
  // burnt when its centre is closer than half its diagonal (0.707 m) to the zone.
  std::vector<SiteCell> free(100, SiteCell::free);
  const SiteGridView grid{free, 10, 10, 1.0, {0, 0}};
  Zone keep = square();
  keep.shape = ZonePolygon{{{2.1, 2.1}, {3.9, 2.1}, {3.9, 3.9}, {2.1, 3.9}}};
  Zone slow = circle();
  slow.kind = ZoneKind::slow;
  slow.shape = ZoneCircle{{8, 8}, 1.0};
  const std::vector<SiteCell> burnt = burn_keep_out_zones(grid, {keep, slow});
  auto at = [&](int x, int y) { return burnt[static_cast<std::size_t>(y * 10 + x)]; };
  EXPECT_EQ(at(2, 2), SiteCell::occupied);  // centre (2.5, 2.5) inside
  EXPECT_EQ(at(3, 3), SiteCell::occupied);
  EXPECT_EQ(at(1, 2), SiteCell::occupied);  // centre 0.6 m from the edge
  EXPECT_EQ(at(4, 3), SiteCell::occupied);
  EXPECT_EQ(at(0, 2), SiteCell::free);  // 1.5 m away
  EXPECT_EQ(at(5, 3), SiteCell::free);
  EXPECT_EQ(at(8, 8), SiteCell::free);  // slow zones are not burnt
  int occupied = 0;
  for (SiteCell c : burnt) occupied += c == SiteCell::occupied ? 1 : 0;
  EXPECT_EQ(occupied, 12);  // 4 × 4 cells less the 4 corners (0.85 m from the zone's corners)
}

TEST(Zones, ValidPolygonsAndCircles) {
  EXPECT_TRUE(validate_zone(square()).empty());
  EXPECT_TRUE(validate_zone(circle()).empty());
  Zone cw = square();  // clockwise is as good
  cw.shape = ZonePolygon{{{0, 0}, {0, 2}, {2, 2}, {2, 0}}};
  EXPECT_TRUE(validate_zone(cw).empty());
}

TEST(Zones, InvalidZonesNameTheField) {
  Zone z = square();
  z.shape = ZonePolygon{{{0, 0}, {2, 0}}};
  auto p = validate_zone(z);
  ASSERT_EQ(p.size(), 1U);
  EXPECT_EQ(p[0].field, "/shape/vertices");

  // A bow tie (with an area, so that the crossing is what is found): edge 2, from (2, 0) to
  // (0, 3), crosses edge 0 at (1.2, 1.2).
  z.shape = ZonePolygon{{{0, 0}, {2, 2}, {2, 0}, {0, 3}}};
  p = validate_zone(z);
  ASSERT_EQ(p.size(), 1U);
  EXPECT_EQ(p[0].field, "/shape/vertices/2");

  // Collinear: no area.
  z.shape = ZonePolygon{{{0, 0}, {1, 1}, {2, 2}}};
  p = validate_zone(z);
  ASSERT_EQ(p.size(), 1U);
  EXPECT_EQ(p[0].field, "/shape/vertices");

  // A vertex that doubles back along its neighbour's edge.
  z.shape = ZonePolygon{{{0, 0}, {2, 0}, {1, 0}, {1, 2}}};
  EXPECT_FALSE(validate_zone(z).empty());

  z.shape = ZonePolygon{{{0, 0}, {std::nan(""), 0}, {2, 2}}};
  p = validate_zone(z);
  ASSERT_EQ(p.size(), 1U);
  EXPECT_EQ(p[0].field, "/shape/vertices/1");

  Zone c = circle();
  c.name = "";
  c.shape = ZoneCircle{{0, 0}, -1.0};
  c.kind = ZoneKind::slow;
  c.speed_limit_mps = std::numeric_limits<double>::infinity();
  p = validate_zone(c);
  ASSERT_EQ(p.size(), 3U);
  EXPECT_EQ(p[0].field, "/name");
  EXPECT_EQ(p[1].field, "/shape/radius_m");
  EXPECT_EQ(p[2].field, "/speed_limit_mps");
}

}  // namespace
}  // namespace agv
