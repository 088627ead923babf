// The follow camera: every vehicle stays in view, motion is smooth, output is deterministic.
#include <formations/render/camera.h>
#include <formations/render/error.h>

#include "test_scene.h"

#include <gtest/gtest.h>

#include <cmath>

namespace formations::render {
namespace {

constexpr double kAspect = 16.0 / 9.0;
constexpr int kW = 1280, kH = 720;

bool allInView(const SceneSnapshot& scene, const CameraView& view) {
  for (const VehicleDraw& v : scene.vehicles) {
    const Point2 p = view.worldToPixel(v.x, v.y, 0.0, kW, kH);
    if (p.x < 0 || p.x > kW || p.y < 0 || p.y > kH) return false;
  }
  return true;
}

TEST(Camera, FirstUpdateFramesTheTeamWithoutSmoothing) {
  const SceneSnapshot scene = test::makeScene(6, 5.0);
  Camera camera;
  const CameraView& view = camera.update(scene, 0.0, kAspect);
  EXPECT_TRUE(allInView(scene, view));
  double minX = 1e9, maxX = -1e9;
  for (const VehicleDraw& v : scene.vehicles) {
    minX = std::min(minX, v.x);
    maxX = std::max(maxX, v.x);
  }
  EXPECT_NEAR(view.centerX, 0.5 * (minX + maxX), 1e-9);
  EXPECT_GE(view.halfHeight, CameraOptions{}.minHalfHeight);
}

TEST(Camera, FollowKeepsEveryVehicleInViewAndMovesSmoothly) {
  for (ViewStyle style : {ViewStyle::kTopDown, ViewStyle::kOblique}) {
    CameraOptions options;
    options.style = style;
    Camera camera(options);
    const double dt = 1.0 / 30.0;
    double lastX = 0.0, lastStep = 0.0, worstJerk = 0.0;
    for (int frame = 0; frame < 600; ++frame) {
      const double t = frame * dt;
      SceneSnapshot scene = test::makeScene(8, t);
      // At 8 s one follower jumps 40 m sideways: the view must widen at once to keep it.
      if (t > 8.0) scene.vehicles.back().y += 40.0;
      const CameraView& view = camera.update(scene, dt, kAspect);
      ASSERT_TRUE(allInView(scene, view)) << "frame " << frame << " style " << static_cast<int>(style);
      if (frame > 1) {
        const double step = view.centerX - lastX;
        worstJerk = std::max(worstJerk, std::abs(step - lastStep));
        lastStep = step;
      } else if (frame == 1) {
        lastStep = view.centerX - lastX;
      }
      lastX = view.centerX;
    }
    // The centre's per-frame step changes gradually (no jitter): under 2 cm/frame².
    EXPECT_LT(worstJerk, 0.02) << "style " << static_cast<int>(style);
  }
}

// A team moving in a straight line at 60 m/s, the centre of its box at (vt, 0); `jumper` of its
// vehicles is thrown 80 m sideways from t = 6 s.
SceneSnapshot straightTeam(double t, bool jump) {
  SceneSnapshot scene;
  for (int i = 0; i < 5; ++i) {
    VehicleDraw v;
    v.x = 60.0 * t - 20.0 * i;
    v.y = 10.0 * (i % 2 ? 1 : -1) * (i + 1) / 2 + (i == 4 ? 10.0 : 0.0);
    if (jump && i == 3 && t >= 6.0) v.y += 80.0;
    scene.vehicles.push_back(v);
  }
  return scene;
}

TEST(Camera, LeadCompensationKeepsASteadilyMovingTeamCentred) {
  const double dt = 0.1;
  for (bool lead : {true, false}) {
    CameraOptions options;
    options.leadCompensation = lead;
    Camera camera(options);
    double offset = 0.0;
    for (int frame = 0; frame <= 100; ++frame) {
      const double t = frame * dt;
      offset = camera.update(straightTeam(t, false), dt, kAspect).centerX - (60.0 * t - 40.0);
    }
    if (lead) {
      EXPECT_NEAR(offset, 0.0, 0.5) << "the view centre follows the box centre without lag";
    } else {
      // Continuous time: v·smoothingTime; the target held over each interval gains dt/2.
      EXPECT_NEAR(offset, -60.0 * (options.smoothingTime - 0.5 * dt), 0.5) << "a spring alone trails";
    }
  }
  // One vehicle jumping sideways moves the aim only by the box change, not by a velocity spike
  // (the mean velocity would jump by 800/5 m/s for a frame): across the motion the view moves
  // exactly as a camera without lead compensation does.
  CameraOptions noLead;
  noLead.leadCompensation = false;
  Camera a, b(noLead);
  for (int frame = 0; frame <= 100; ++frame) {
    const double t = frame * dt;
    const CameraView& va = a.update(straightTeam(t, true), dt, kAspect);
    const CameraView& vb = b.update(straightTeam(t, true), dt, kAspect);
    EXPECT_NEAR(va.centerY, vb.centerY, 1e-9) << "frame " << frame;
  }
}

TEST(Camera, ZoomHasADeadBandAgainstJitter) {
  Camera camera;
  SceneSnapshot scene = test::makeScene(4, 2.0, VehicleKind::kCar, false);
  camera.update(scene, 0.0, kAspect);
  const double initial = camera.view().halfHeight;
  // Small oscillation of the team's spread does not make the zoom breathe.
  for (int frame = 0; frame < 300; ++frame) {
    SceneSnapshot s = scene;
    for (VehicleDraw& v : s.vehicles) v.y *= 1.0 + 0.05 * std::sin(frame * 0.3);
    camera.update(s, 1.0 / 30.0, kAspect);
  }
  EXPECT_NEAR(camera.view().halfHeight, initial, 0.12 * initial);
}

TEST(Camera, OverviewOnlyZoomsOutAndFixedNeverMoves) {
  CameraOptions options;
  options.mode = CameraMode::kOverview;
  Camera overview(options);
  double last = 0.0;
  for (int frame = 0; frame < 200; ++frame) {
    const CameraView& v = overview.update(test::makeScene(3, frame * 0.1), 0.1, kAspect);
    EXPECT_GE(v.halfHeight, last - 1e-9);
    last = v.halfHeight;
  }
  options.mode = CameraMode::kFixed;
  options.fixed.centerX = 12.0;
  options.fixed.halfHeight = 40.0;
  Camera fixed(options);
  const CameraView& v = fixed.update(test::makeScene(3, 50.0), 0.1, kAspect);
  EXPECT_EQ(v.centerX, 12.0);
  EXPECT_EQ(v.halfHeight, 40.0);
}

TEST(Camera, SameInputsGiveTheSameViews) {
  Camera a, b;
  for (int frame = 0; frame < 50; ++frame) {
    const SceneSnapshot scene = test::makeScene(5, frame * 0.2);
    const CameraView& va = a.update(scene, 0.2, kAspect);
    const CameraView& vb = b.update(scene, 0.2, kAspect);
    ASSERT_EQ(va.centerX, vb.centerX);
    ASSERT_EQ(va.centerY, vb.centerY);
    ASSERT_EQ(va.halfHeight, vb.halfHeight);
  }
}

TEST(Camera, ObliqueLookAtPointProjectsToTheImageCentre) {
  CameraView view;
  view.style = ViewStyle::kOblique;
  view.centerX = 30.0;
  view.centerY = -4.0;
  view.halfHeight = 15.0;
  const Point2 p = view.worldToPixel(30.0, -4.0, 0.0, kW, kH);
  EXPECT_NEAR(p.x, kW / 2.0, 1e-6);
  EXPECT_NEAR(p.y, kH / 2.0, 1e-6);
  // Ground across the view direction at the look-at point: metresPerPixel is exact there.
  const Point2 q = view.worldToPixel(30.0 + 1.0, -4.0, 0.0, kW, kH);  // azimuth north: +x is right
  EXPECT_NEAR(q.x - p.x, 1.0 / view.metresPerPixel(kH), 1e-6);
  EXPECT_NEAR(q.y, p.y, 1e-6);
  // The eye is above and south of the look-at point.
  EXPECT_GT(view.eye()[2], 0.0);
  EXPECT_LT(view.eye()[1], -4.0);
}

TEST(Camera, ParsesCameraSpecs) {
  EXPECT_EQ(parseCameraSpec("follow").mode, CameraMode::kFollow);
  EXPECT_EQ(parseCameraSpec("follow").style, ViewStyle::kTopDown);
  EXPECT_EQ(parseCameraSpec("overview-3d").mode, CameraMode::kOverview);
  EXPECT_EQ(parseCameraSpec("overview-3d").style, ViewStyle::kOblique);
  EXPECT_EQ(parseCameraSpec("fixed").mode, CameraMode::kFixed);
  EXPECT_TRUE(parseCameraSpec("chase-3d").chase);
  try {
    parseCameraSpec("orbit");
    FAIL() << "orbit is not a camera";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("follow-3d"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace formations::render
