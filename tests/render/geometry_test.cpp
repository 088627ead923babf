// The renderer's CPU geometry helpers against brute force: disjoint box covers and convex hulls.
#include "geometry_builders.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace formations::render::detail {
namespace {

TEST(DisjointBoxes, CoverTheUnionOfTheBoxesExactlyOnce) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(0, 63), size(0, 20);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<PixelBox> boxes;
    const int n = 1 + trial % 12;
    for (int i = 0; i < n; ++i) {
      const int x = coord(rng), y = coord(rng);
      boxes.push_back({x, y, std::min(64, x + size(rng)), std::min(64, y + size(rng))});  // some empty
    }
    int inUnion[64][64] = {}, covered[64][64] = {};
    for (const PixelBox& b : boxes)
      for (int y = b.y0; y < b.y1; ++y)
        for (int x = b.x0; x < b.x1; ++x) inUnion[y][x] = 1;
    const std::vector<PixelBox> out = disjointBoxes(boxes);
    for (const PixelBox& b : out) {
      ASSERT_LT(b.x0, b.x1);
      ASSERT_LT(b.y0, b.y1);
      for (int y = b.y0; y < b.y1; ++y)
        for (int x = b.x0; x < b.x1; ++x) ++covered[y][x];
    }
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) ASSERT_EQ(covered[y][x], inUnion[y][x]) << "trial " << trial << " pixel " << x << "," << y;
    // Bands of one box stay one box.
    if (n == 1 && boxes[0].x1 > boxes[0].x0 && boxes[0].y1 > boxes[0].y0) {
      EXPECT_EQ(out.size(), 1u);
    }
  }
}

double cross(const Point2& o, const Point2& a, const Point2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

TEST(ConvexHull, IsStrictlyConvexCounterClockwiseAndContainsEveryPoint) {
  std::mt19937 rng(11);
  std::normal_distribution<double> d(0.0, 3.0);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<Point2> points;
    const int n = 3 + trial % 40;
    for (int i = 0; i < n; ++i) points.push_back({d(rng), d(rng)});
    if (trial % 5 == 0) points.push_back(points.front());  // duplicates
    if (trial % 7 == 0) points.push_back({0.5 * (points[0].x + points[1].x), 0.5 * (points[0].y + points[1].y)});
    const std::vector<Point2> input = points;
    std::vector<Point2> hull;
    convexHull(points, hull);
    ASSERT_GE(hull.size(), 3u);
    const std::size_t m = hull.size();
    for (std::size_t i = 0; i < m; ++i) {
      // Every corner turns left (strictly convex, counter-clockwise) and is an input point.
      EXPECT_GT(cross(hull[i], hull[(i + 1) % m], hull[(i + 2) % m]), 0.0) << "trial " << trial;
      bool isInput = false;
      for (const Point2& p : input) isInput |= p.x == hull[i].x && p.y == hull[i].y;
      EXPECT_TRUE(isInput);
      // Every input point is on the inner side of every edge.
      for (const Point2& p : input) EXPECT_GE(cross(hull[i], hull[(i + 1) % m], p), -1e-9) << "trial " << trial;
    }
  }
}

TEST(ConvexHull, CollinearOrTooFewPointsSpanNoArea) {
  std::vector<Point2> line{{0, 0}, {1, 1}, {2, 2}, {3, 3}}, two{{0, 0}, {1, 0}}, hull;
  convexHull(line, hull);
  EXPECT_LT(hull.size(), 3u);
  convexHull(two, hull);
  EXPECT_LT(hull.size(), 3u);
  std::vector<Point2> square{{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.5}, {0.5, 0}};
  convexHull(square, hull);
  ASSERT_EQ(hull.size(), 4u);
  EXPECT_EQ(hull[0].x, 0.0);
  EXPECT_EQ(hull[0].y, 0.0);
  EXPECT_EQ(hull[1].x, 1.0);  // counter-clockwise: (0,0) → (1,0) → (1,1) → (0,1)
  EXPECT_EQ(hull[1].y, 0.0);
}

}  // namespace
}  // namespace formations::render::detail
