#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace agv {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
const Vec2 kX{1.0, 0.0};

// ---------- circles ----------

TEST(RayCastCircle, HitsNearSide) {
  // Origin 0 along +x, circle (3,0) r=1: first contact at x = 3 − 1 = 2.
  const auto t = ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, kX, 10.0);
  ASSERT_TRUE(t.has_value());
  EXPECT_DOUBLE_EQ(*t, 2.0);
}

TEST(RayCastCircle, TangentRayTouchesAtTheFootOfThePerpendicular) {
  // Circle (3,1) r=1 touches the x axis at (3,0): discriminant 0, t = 3.
  const auto t = ray_cast_circle({3.0, 1.0}, 1.0, {0.0, 0.0}, kX, 10.0);
  ASSERT_TRUE(t.has_value());
  EXPECT_DOUBLE_EQ(*t, 3.0);
  // Lifted by 1e-9 the circle no longer touches the ray.
  EXPECT_FALSE(ray_cast_circle({3.0, 1.0 + 1e-9}, 1.0, {0.0, 0.0}, kX, 10.0).has_value());
}

TEST(RayCastCircle, DiagonalRay) {
  // Circle (3,4) r=1 along (0.6, 0.8): centre at distance 5, hit at 5 − 1 = 4.
  const auto t = ray_cast_circle({3.0, 4.0}, 1.0, {0.0, 0.0}, {0.6, 0.8}, 10.0);
  ASSERT_TRUE(t.has_value());
  EXPECT_NEAR(*t, 4.0, 1e-12);
}

TEST(RayCastCircle, OriginInsideOrOnSurfaceHitsAtZero) {
  // A lidar inside an obstacle sees range 0 (documented choice), whatever the direction.
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {3.0, 0.5}, kX, 10.0), 0.0);
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {3.0, 0.5}, {-1.0, 0.0}, 10.0), 0.0);
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {2.0, 0.0}, {-1.0, 0.0}, 10.0), 0.0);
}

TEST(RayCastCircle, MissesBehindBeyondRangeAndOnBadInput) {
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, {-1.0, 0.0}, 10.0).has_value());
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, kX, 1.5).has_value());
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, kX, 2.0), 2.0);  // range inclusive
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, {2.0, 0.0}, 10.0), 2.0);  // normalised
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, 1.0, {kNaN, 0.0}, kX, 10.0).has_value());
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, kNaN, {0.0, 0.0}, kX, 10.0).has_value());
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, {0.0, 0.0}, 10.0).has_value());
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, kX, kNaN).has_value());
  EXPECT_FALSE(ray_cast_circle({3.0, 0.0}, -1.0, {0.0, 0.0}, kX, 10.0).has_value());
  EXPECT_EQ(ray_cast_circle({3.0, 0.0}, 1.0, {0.0, 0.0}, kX, kInf), 2.0);
}

TEST(RayCast, CircleShapeDispatches) {
  EXPECT_EQ(ray_cast(Shape{Circle{{3.0, 0.0}, 1.0}}, {0.0, 0.0}, kX, 10.0), 2.0);
}

// ---------- polygons: the square [2,4] × [−1,1] ----------

Polygon square() { return Polygon{{{2.0, -1.0}, {4.0, -1.0}, {4.0, 1.0}, {2.0, 1.0}}}; }

TEST(RayCastPolygon, Square) {
  const Shape s{square()};
  EXPECT_EQ(ray_cast(s, {0.0, 0.0}, kX, 10.0), 2.0);
  EXPECT_EQ(ray_cast(s, {0.0, 0.5}, kX, 10.0), 2.0);
  EXPECT_EQ(ray_cast(s, {3.0, 3.0}, {0.0, -1.0}, 10.0), 2.0);  // top edge y = 1
  EXPECT_EQ(ray_cast(s, {6.0, 0.0}, {-1.0, 0.0}, 10.0), 2.0);  // right edge x = 4
  // y = x from the origin passes above the square (it reaches x = 2 at y = 2).
  EXPECT_FALSE(ray_cast(s, {0.0, 0.0}, {std::sqrt(0.5), std::sqrt(0.5)}, 10.0).has_value());
  EXPECT_FALSE(ray_cast(s, {0.0, 0.0}, kX, 1.9).has_value());
}

TEST(RayCastPolygon, InsideOrOnBoundaryHitsAtZero) {
  const Shape s{square()};
  EXPECT_EQ(ray_cast(s, {3.0, 0.0}, kX, 10.0), 0.0);
  EXPECT_EQ(ray_cast(s, {3.0, 0.0}, {0.0, 1.0}, 10.0), 0.0);
  EXPECT_EQ(ray_cast(s, {2.0, 0.0}, {-1.0, 0.0}, 10.0), 0.0);  // on the left edge, facing out
}

TEST(RayCastPolygon, RayAlongAnEdgeAndDegenerateEdges) {
  // Along the line of the top edge y = 1: touches the corner (2,1) at t = 2.
  EXPECT_EQ(ray_cast(Shape{square()}, {0.0, 1.0}, kX, 10.0), 2.0);
  // A repeated vertex (zero-length edge) changes nothing.
  Polygon dup{{{2.0, -1.0}, {2.0, -1.0}, {4.0, -1.0}, {4.0, 1.0}, {2.0, 1.0}, {2.0, 1.0}}};
  EXPECT_EQ(ray_cast(Shape{dup}, {0.0, 0.0}, kX, 10.0), 2.0);
  EXPECT_EQ(ray_cast(Shape{dup}, {3.0, 3.0}, {0.0, -1.0}, 10.0), 2.0);
  // One vertex: a point; two vertices: a segment.
  EXPECT_EQ(ray_cast(Shape{Polygon{{{5.0, 0.0}}}}, {0.0, 0.0}, kX, 10.0), 5.0);
  EXPECT_EQ(ray_cast(Shape{Polygon{{{5.0, -1.0}, {5.0, 1.0}}}}, {0.0, 0.0}, kX, 10.0), 5.0);
  EXPECT_FALSE(ray_cast(Shape{Polygon{}}, {0.0, 0.0}, kX, 10.0).has_value());
  EXPECT_FALSE(
      ray_cast(Shape{Polygon{{{2.0, -1.0}, {kNaN, 0.0}, {4.0, 1.0}}}}, {0.0, 0.0}, kX, 10.0)
          .has_value());
}

TEST(Clearance, SquareSignedDistance) {
  const Shape s{square()};
  EXPECT_DOUBLE_EQ(clearance(s, {0.0, 0.0}), 2.0);
  EXPECT_DOUBLE_EQ(clearance(s, {3.0, 0.0}), -1.0);  // centre: 1 m from every edge
  EXPECT_DOUBLE_EQ(clearance(s, {3.5, 0.0}), -0.5);
  EXPECT_DOUBLE_EQ(clearance(s, {5.0, 2.0}), std::sqrt(2.0));  // to the corner (4,1)
  EXPECT_DOUBLE_EQ(clearance(s, {2.0, 0.0}), 0.0);
}

TEST(Clearance, ConcavePolygonInsideTheNotch) {
  // L-shape: [0,2]×[0,2] minus [1,2]×[1,2]. (1.5,1.5) is in the notch, outside the polygon,
  // 0.5 from the inner corner's two edges; (0.5,1.5) is inside, 0.5 from the left and the
  // notch edge x = 1.
  const Shape l{Polygon{{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}}};
  EXPECT_DOUBLE_EQ(clearance(l, {1.5, 1.5}), 0.5);
  EXPECT_DOUBLE_EQ(clearance(l, {0.5, 1.5}), -0.5);
  // A ray from inside the notch towards −x hits the notch wall x = 1 at 0.5.
  EXPECT_EQ(ray_cast(l, {1.5, 1.5}, {-1.0, 0.0}, 10.0), 0.5);
}

// ---------- walls: a = (2,−1), b = (2,1) ----------

TEST(RayCastWall, ThicknessIsARectangleAroundTheSegment) {
  const Shape thick{Wall{{2.0, -1.0}, {2.0, 1.0}, 0.2}};  // x ∈ [1.9, 2.1], y ∈ [−1, 1]
  EXPECT_NEAR(*ray_cast(thick, {0.0, 0.0}, kX, 10.0), 1.9, 1e-15);
  EXPECT_NEAR(*ray_cast(thick, {4.0, 0.0}, {-1.0, 0.0}, 10.0), 1.9, 1e-15);
  // Flat end at y = 1 (a capsule would give 3.9).
  EXPECT_NEAR(*ray_cast(thick, {2.0, 5.0}, {0.0, -1.0}, 10.0), 4.0, 1e-15);
  EXPECT_EQ(ray_cast(thick, {2.0, 0.0}, kX, 10.0), 0.0);  // inside the wall
  const Shape thin{Wall{{2.0, -1.0}, {2.0, 1.0}, 0.0}};
  EXPECT_EQ(ray_cast(thin, {0.0, 0.0}, kX, 10.0), 2.0);
  EXPECT_FALSE(ray_cast(thin, {0.0, 1.5}, kX, 10.0).has_value());  // passes above its end
  // Zero-length wall: the point a.
  EXPECT_EQ(ray_cast(Shape{Wall{{1.0, 1.0}, {1.0, 1.0}, 0.5}}, {0.0, 1.0}, kX, 10.0), 1.0);
  EXPECT_FALSE(
      ray_cast(Shape{Wall{{2.0, -1.0}, {2.0, 1.0}, kNaN}}, {0.0, 0.0}, kX, 10.0).has_value());
}

TEST(RayCastWall, DiagonalWallAndClockwisePolygon) {
  // Wall on the line x + y = 2, 0.2 m thick: along (1,1)/√2 the centre line is √2 away, the
  // near face 0.1 m closer. Same number for the clearance of the origin.
  const Shape w{Wall{{2.0, 0.0}, {0.0, 2.0}, 0.2}};
  const Vec2 diag{std::sqrt(0.5), std::sqrt(0.5)};
  EXPECT_NEAR(*ray_cast(w, {0.0, 0.0}, diag, 10.0), std::sqrt(2.0) - 0.1, 1e-15);
  EXPECT_NEAR(clearance(w, {0.0, 0.0}), std::sqrt(2.0) - 0.1, 1e-15);
  // The square listed clockwise behaves the same.
  const Shape cw{Polygon{{{2.0, 1.0}, {4.0, 1.0}, {4.0, -1.0}, {2.0, -1.0}}}};
  EXPECT_EQ(ray_cast(cw, {0.0, 0.0}, kX, 10.0), 2.0);
  EXPECT_DOUBLE_EQ(clearance(cw, {3.0, 0.0}), -1.0);
}

TEST(Clearance, WallValues) {
  const Shape thick{Wall{{2.0, -1.0}, {2.0, 1.0}, 0.2}};
  EXPECT_NEAR(clearance(thick, {0.0, 0.0}), 1.9, 1e-15);
  EXPECT_NEAR(clearance(thick, {2.0, 0.0}), -0.1, 1e-15);
  EXPECT_NEAR(clearance(thick, {2.05, 0.9}), -0.05, 1e-15);
  EXPECT_NEAR(clearance(thick, {2.0, 3.0}), 2.0, 1e-15);  // flat end
  // Beyond the corner (2.1, 1): √(0.4² + 0.5²) = √0.41.
  EXPECT_NEAR(clearance(thick, {2.5, 1.5}), std::sqrt(0.41), 1e-15);
  const Shape thin{Wall{{2.0, -1.0}, {2.0, 1.0}, 0.0}};
  EXPECT_DOUBLE_EQ(clearance(thin, {2.0, 0.0}), 0.0);  // a segment has no inside
  EXPECT_DOUBLE_EQ(clearance(thin, {3.0, 0.0}), 1.0);
  EXPECT_DOUBLE_EQ(clearance(Shape{Wall{{1.0, 1.0}, {1.0, 1.0}, 0.3}}, {4.0, 5.0}), 5.0);
}

TEST(Clearance, CircleAndBadInput) {
  EXPECT_DOUBLE_EQ(clearance(Shape{Circle{{3.0, 4.0}, 1.0}}, {0.0, 0.0}), 4.0);
  EXPECT_DOUBLE_EQ(clearance(Shape{Circle{{3.0, 4.0}, 1.0}}, {3.0, 4.0}), -1.0);
  EXPECT_EQ(clearance(Shape{Circle{{3.0, 4.0}, 1.0}}, {kNaN, 0.0}), kInf);
  EXPECT_EQ(clearance(Shape{Circle{{kNaN, 4.0}, 1.0}}, {0.0, 0.0}), kInf);
  EXPECT_EQ(clearance(Shape{Polygon{}}, {0.0, 0.0}), kInf);
}

TEST(BoundingCircle, EnclosesEachShape) {
  const Circle c = bounding_circle(Shape{Circle{{1.0, 2.0}, 0.7}});
  EXPECT_EQ(c.center, (Vec2{1.0, 2.0}));
  EXPECT_EQ(c.radius_m, 0.7);
  const Circle sq = bounding_circle(Shape{square()});
  EXPECT_EQ(sq.center, (Vec2{3.0, 0.0}));
  EXPECT_DOUBLE_EQ(sq.radius_m, std::sqrt(2.0));
  const Circle w = bounding_circle(Shape{Wall{{2.0, -1.0}, {2.0, 1.0}, 0.2}});
  EXPECT_NEAR(w.center.x, 2.0, 1e-15);
  EXPECT_NEAR(w.center.y, 0.0, 1e-15);
  EXPECT_NEAR(w.radius_m, std::hypot(1.0, 0.1), 1e-15);
  // Every surface point found by a ray lies inside the bounding circle.
  const Shape l{Polygon{{{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}}};
  const Circle lb = bounding_circle(l);
  for (int k = 0; k < 36; ++k) {
    const double a = k * kPi / 18.0;
    const Vec2 dir{std::cos(a), std::sin(a)};
    const Vec2 o = lb.center + 5.0 * dir;
    const auto t = ray_cast(l, o, -1.0 * dir, 10.0);
    ASSERT_TRUE(t.has_value()) << k;
    EXPECT_LE(norm(o + *t * (-1.0 * dir) - lb.center), lb.radius_m + 1e-12) << k;
  }
}

// ---------- dynamic obstacles: path (0,0) → (4,0) → (4,3), length 7 ----------

DynamicObstacle mover(bool loop) {
  DynamicObstacle d;
  d.path = {{0.0, 0.0}, {4.0, 0.0}, {4.0, 3.0}};
  d.speed_mps = 1.0;
  d.loop = loop;
  return d;
}

void expect_at(const DynamicObstacle& d, double t, Vec2 want) {
  const Vec2 p = d.position_at(t);
  EXPECT_NEAR(p.x, want.x, 1e-12) << "t=" << t;
  EXPECT_NEAR(p.y, want.y, 1e-12) << "t=" << t;
}

TEST(DynamicObstacle, PingPong) {
  const DynamicObstacle d = mover(false);
  expect_at(d, -1.0, {0.0, 0.0});
  expect_at(d, 0.0, {0.0, 0.0});
  expect_at(d, 2.0, {2.0, 0.0});
  expect_at(d, 5.0, {4.0, 1.0});
  expect_at(d, 7.0, {4.0, 3.0});   // the far end
  expect_at(d, 8.0, {4.0, 2.0});   // coming back: s = 14 − 8 = 6
  expect_at(d, 12.0, {2.0, 0.0});  // s = 2
  expect_at(d, 14.0, {0.0, 0.0});  // one full period 2·7
  expect_at(d, 16.0, {2.0, 0.0});
}

TEST(DynamicObstacle, LoopClosesBackToTheStart) {
  // Loop route adds the closing segment (4,3) → (0,0) of length 5: period 12.
  const DynamicObstacle d = mover(true);
  expect_at(d, 5.0, {4.0, 1.0});
  expect_at(d, 7.0, {4.0, 3.0});
  expect_at(d, 9.0, {2.4, 1.8});  // 2 m along the closing segment: (4,3) + 0.4·(−4,−3)
  expect_at(d, 12.0, {0.0, 0.0});
  expect_at(d, 13.0, {1.0, 0.0});
}

TEST(DynamicObstacle, StartTimeSpeedAndDegeneratePaths) {
  DynamicObstacle d = mover(false);
  d.start_time_s = 10.0;
  d.speed_mps = 2.0;
  expect_at(d, 5.0, {0.0, 0.0});  // waits at path[0]
  expect_at(d, 11.0, {2.0, 0.0});
  expect_at(d, 13.0, {4.0, 2.0});  // s = 6
  d.speed_mps = 0.0;
  expect_at(d, 13.0, {0.0, 0.0});
  d.speed_mps = kNaN;
  expect_at(d, 13.0, {0.0, 0.0});
  DynamicObstacle one;
  one.path = {{1.0, 2.0}};
  expect_at(one, 100.0, {1.0, 2.0});
  DynamicObstacle same;  // all points equal: zero length
  same.path = {{1.0, 2.0}, {1.0, 2.0}};
  expect_at(same, 100.0, {1.0, 2.0});
  DynamicObstacle dup = mover(false);  // a repeated point (zero-length segment) is skipped
  dup.path = {{0.0, 0.0}, {4.0, 0.0}, {4.0, 0.0}, {4.0, 3.0}};
  expect_at(dup, 5.0, {4.0, 1.0});
  expect_at(dup, 8.0, {4.0, 2.0});
  EXPECT_EQ(DynamicObstacle{}.position_at(1.0), (Vec2{}));  // no path at all
}

}  // namespace
}  // namespace agv
