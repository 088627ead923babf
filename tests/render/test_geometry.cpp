// The renderer's CPU geometry helpers against brute force: disjoint box covers, convex hulls, and
// the mesh parts whose hulls are drawn as shadows and slot ghosts.
#include "geometry_builders.h"
#include "mesh.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <string>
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

// Shadows and slot ghosts are drawn as the convex hulls of each mesh part's projection; for
// the shipped meshes that must cover exactly the union of the projected solid triangles. Both
// sides by brute force on a grid, for straight down and several light directions.
TEST(MeshParts, HullsOfThePartsCoverExactlyTheProjectedTriangles) {
  for (const char* name : {"aircraft", "car"}) {
    const MeshData mesh = loadMesh(std::string(FORMATIONS_ASSETS_DIR) + "/meshes/" + name + ".obj");
    ASSERT_FALSE(mesh.parts.empty()) << name;
    for (const std::array<double, 2> k : {std::array<double, 2>{0.0, 0.0}, {-0.49, 0.58}, {0.8, 0.1}, {-0.3, -1.2}}) {
      auto project = [&](std::uint32_t i) {
        const float* p = mesh.positions.data() + 3 * static_cast<std::size_t>(i);
        return Point2{p[0] - k[0] * p[2], p[1] - k[1] * p[2]};
      };
      std::vector<std::vector<Point2>> hulls;
      for (const auto& part : mesh.parts) {
        std::vector<Point2> points, hull;
        for (std::uint32_t i : part) points.push_back(project(i));
        convexHull(points, hull);
        if (hull.size() >= 3) hulls.push_back(hull);
      }
      // Signed distance of q to the left of a → b, in mesh units.
      auto side = [](const Point2& a, const Point2& b, const Point2& q) {
        return ((b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x)) / std::hypot(b.x - a.x, b.y - a.y);
      };
      constexpr double kEdge = 2e-3;  // points this close to an edge are not judged
      int judged = 0, mismatched = 0;
      for (double y = -0.8; y <= 0.8; y += 0.006) {
        for (double x = -0.8; x <= 0.8; x += 0.006) {
          const Point2 q{x, y};
          bool nearEdge = false, inTriangles = false, inHulls = false;
          for (std::size_t t = 0; t + 2 < mesh.solid.size(); t += 3) {
            const Point2 a = project(mesh.solid[t]), b = project(mesh.solid[t + 1]), c = project(mesh.solid[t + 2]);
            const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
            if (std::abs(area) < 1e-12) continue;
            const double s0 = side(a, b, q), s1 = side(b, c, q), s2 = side(c, a, q);
            const double sign = area > 0 ? 1.0 : -1.0;
            if (sign * s0 >= 0 && sign * s1 >= 0 && sign * s2 >= 0) inTriangles = true;
          }
          for (const auto& h : hulls) {
            bool inside = true;
            for (std::size_t e = 0; e < h.size(); ++e) {
              const double d = side(h[e], h[(e + 1) % h.size()], q);
              if (std::abs(d) < kEdge) nearEdge = true;
              if (d < 0) inside = false;
            }
            inHulls |= inside;
          }
          if (nearEdge) continue;
          ++judged;
          if (inTriangles != inHulls) ++mismatched;
        }
      }
      EXPECT_GT(judged, 10000);
      EXPECT_EQ(mismatched, 0) << name << " with light offset " << k[0] << ", " << k[1];
    }
  }
}

}  // namespace
}  // namespace formations::render::detail
