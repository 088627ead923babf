// The renderer's per-frame vehicle stream on the CPU, checked against the vehicles' drawn
// footprints and against the camera's own world-to-pixel mapping.
#include <formations/render/camera.h>
#include <formations/render/renderer.h>
#include <formations/render/scene.h>

#include "frame_settings.h"
#include "vehicle_geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace formations::render::detail {
namespace {

FrameSettings trueSizeSettings() {
  FrameSettings s;
  s.options.width = 320;
  s.options.height = 180;
  s.options.minVehiclePixels = 0.0;  // vehicles at their true size
  s.options.meshDir = defaultMeshDir();
  return s;
}

struct Extent {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
};

// The x-y extent of the vertices that `range` indexes.
Extent extentOf(const VehicleGeometry& g, const VehicleGeometry::IndexRange& range) {
  Extent e;
  for (std::size_t k = range.first; k < range.first + range.count; ++k) {
    const float* v = g.vertices().data() + VehicleGeometry::kFloatsPerVertex * g.indices()[k];
    e.x0 = std::min(e.x0, double(v[0]));
    e.y0 = std::min(e.y0, double(v[1]));
    e.x1 = std::max(e.x1, double(v[0]));
    e.y1 = std::max(e.y1, double(v[1]));
  }
  return e;
}

// The ghost is the car's silhouette without its detail faces (mirrors): inside the length ×
// width footprint, nearly filling it, and turned with the slot.
TEST(VehicleGeometry, SlotGhostOfACarFillsItsFootprintAndTurnsWithTheSlot) {
  const FrameSettings s = trueSizeSettings();
  VehicleGeometry geometry(s.options.meshDir);
  Extent extents[2];
  for (int turn = 0; turn < 2; ++turn) {
    SceneSnapshot scene;
    SlotGhost ghost;
    ghost.kind = VehicleKind::kCar;
    ghost.x = 30.0;
    ghost.y = -12.0;
    ghost.theta = turn == 0 ? 0.0 : std::acos(0.0);  // along +x, along +y
    ghost.length = 4.5;
    ghost.width = 1.8;
    scene.slots.push_back(ghost);
    const VehicleGeometry::Ranges r = geometry.build(s, scene, 0.1);
    ASSERT_GT(r.ghosts.count, 0u);
    EXPECT_EQ(r.shadows.count, 0u);  // no vehicles, only a slot
    EXPECT_EQ(r.lit.count, 0u);
    extents[turn] = extentOf(geometry, r.ghosts);
    for (std::size_t k = r.ghosts.first; k < r.ghosts.first + r.ghosts.count; ++k) {
      const float* v = geometry.vertices().data() + VehicleGeometry::kFloatsPerVertex * geometry.indices()[k];
      ASSERT_EQ(v[2], 0.0f);         // flat on the ground
      ASSERT_FLOAT_EQ(v[9], 0.30f);  // translucent
    }
  }
  const Extent& e = extents[0];
  EXPECT_GE(e.x0, 30.0 - 2.25 - 1e-4);
  EXPECT_LE(e.x1, 30.0 + 2.25 + 1e-4);
  EXPECT_GE(e.y0, -12.0 - 0.9 - 1e-4);
  EXPECT_LE(e.y1, -12.0 + 0.9 + 1e-4);
  EXPECT_GT(e.x1 - e.x0, 0.95 * 4.5);
  EXPECT_GT(e.y1 - e.y0, 0.90 * 1.8);
  // A quarter turn about the slot centre: (x, y) -> (30 - (y + 12), -12 + (x - 30)).
  const Extent& q = extents[1];
  EXPECT_NEAR(q.x0, 30.0 - (e.y1 + 12.0), 1e-4);
  EXPECT_NEAR(q.x1, 30.0 - (e.y0 + 12.0), 1e-4);
  EXPECT_NEAR(q.y0, -12.0 + (e.x0 - 30.0), 1e-4);
  EXPECT_NEAR(q.y1, -12.0 + (e.x1 - 30.0), 1e-4);
}

TEST(VehicleGeometry, ShadowsFollowTheOptionAndNonFinitePosesAreLeftOut) {
  FrameSettings s = trueSizeSettings();
  VehicleGeometry geometry(s.options.meshDir);
  SceneSnapshot scene;
  VehicleDraw car;
  car.kind = VehicleKind::kCar;
  car.length = 4.5;
  car.width = 1.8;
  scene.vehicles.push_back(car);
  VehicleDraw lost = car;
  lost.x = std::nan("");
  scene.vehicles.push_back(lost);
  const VehicleGeometry::Ranges withShadows = geometry.build(s, scene, 0.1);
  EXPECT_GT(withShadows.shadows.count, 0u);
  const std::size_t litOne = withShadows.lit.count;
  EXPECT_GT(litOne, 0u);
  scene.vehicles.pop_back();
  EXPECT_EQ(geometry.build(s, scene, 0.1).lit.count, litOne);  // the non-finite car drew nothing
  s.options.drawShadows = false;
  const VehicleGeometry::Ranges without = geometry.build(s, scene, 0.1);
  EXPECT_EQ(without.shadows.count, 0u);
  EXPECT_EQ(without.lit.count, litOne);
}

TEST(VehicleGeometry, LayerBoxesHoldTheFootprintAsTheCameraProjectsIt) {
  const FrameSettings s = trueSizeSettings();
  VehicleGeometry geometry(s.options.meshDir);
  CameraView view;  // top-down
  view.centerX = 3.0;
  view.centerY = 1.0;
  view.halfHeight = 12.0;
  const double mpp = view.metresPerPixel(s.options.height);
  const auto vp = view.viewProjection(s.options.width, s.options.height);
  SceneSnapshot scene;
  VehicleDraw car;
  car.kind = VehicleKind::kCar;
  car.x = 5.0;
  car.y = -2.0;
  car.theta = 0.6;
  car.length = 4.5;
  car.width = 1.8;
  scene.vehicles.push_back(car);
  const std::vector<PixelBox>& boxes = geometry.layerBoxes(s, scene, vp, mpp);
  ASSERT_FALSE(boxes.empty());
  const double c = std::cos(car.theta), sn = std::sin(car.theta);
  for (const double u : {-2.25, 2.25})
    for (const double v : {-0.9, 0.9}) {
      const Point2 p = view.worldToPixel(car.x + c * u - sn * v, car.y + sn * u + c * v, 0.0, s.options.width,
                                         s.options.height);
      const double glY = s.options.height - p.y;  // the boxes are in GL orientation, y up
      const bool inside = std::any_of(boxes.begin(), boxes.end(), [&](const PixelBox& b) {
        return p.x >= b.x0 && p.x <= b.x1 && glY >= b.y0 && glY <= b.y1;
      });
      EXPECT_TRUE(inside) << "corner (" << u << ", " << v << ") at pixel " << p.x << ", " << glY;
    }
  for (const PixelBox& b : boxes) {  // and not the whole image: the car is 2 % of it
    EXPECT_LT((b.x1 - b.x0) * (b.y1 - b.y0), s.options.width * s.options.height / 10);
  }
}

}  // namespace
}  // namespace formations::render::detail
