// Renders known scenes off-screen and checks the pixels against independent geometry: the
// top-down projection is an affine map written out here, not the library's.
#include <formations/render/error.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/renderer.h>

#include "test_scene.h"

#include <unistd.h>

#include <gtest/gtest.h>

#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb_image.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

namespace formations::render {
namespace {

constexpr int kW = 320, kH = 240;
constexpr double kHalfHeight = 20.0;                 // m: 40 m over 240 rows
constexpr double kMpp = 2.0 * kHalfHeight / kH;      // m per pixel
constexpr double kGrid = 5.0;                        // m

RendererOptions smallOptions() {
  RendererOptions o;
  o.width = kW;
  o.height = kH;
  o.meshDir = std::string(FORMATIONS_ASSETS_DIR) + "/meshes";
  o.gridSpacing = kGrid;
  o.drawHud = false;
  o.drawScaleBar = false;
  o.maxLabels = 0;
  return o;
}

CameraView fixedView() {
  CameraView v;
  v.centerX = 0.0;
  v.centerY = 0.0;
  v.halfHeight = kHalfHeight;
  return v;
}

// Independent top-down mapping: image centre at the world origin, +x right, +y up.
double columnOf(double x) { return kW / 2.0 + x / kMpp; }
double rowOf(double y) { return kH / 2.0 - y / kMpp; }

struct Probe {
  double x, y, theta;
  Rgb colour;
  VehicleKind kind;
};

const Probe kProbes[] = {
    {-10.0, 6.0, 0.3, {0.10f, 0.30f, 0.90f}, VehicleKind::kCar},
    {8.0, 7.0, -0.4, {0.10f, 0.80f, 0.20f}, VehicleKind::kCar},
    {-7.0, -8.0, 2.0, {1.00f, 0.55f, 0.00f}, VehicleKind::kAircraft},
    {9.0, -6.5, 1.2, {0.60f, 0.20f, 0.80f}, VehicleKind::kAircraft},
};

SceneSnapshot probeScene() {
  SceneSnapshot scene;
  scene.time = 1.5;
  for (const Probe& p : kProbes) {
    VehicleDraw v;
    v.x = p.x;
    v.y = p.y;
    v.theta = p.theta;
    v.colour = p.colour;
    v.kind = p.kind;
    v.length = p.kind == VehicleKind::kCar ? 4.5 : 6.0;
    v.width = p.kind == VehicleKind::kCar ? 1.9 : 6.0;
    scene.vehicles.push_back(v);
  }
  return scene;
}

int channel(float c) { return static_cast<int>(std::lround(c * 255.0f)); }

// The smallest per-channel distance between `colour` and a pixel within `radius` of (cx, cy).
int nearestColourDistance(const Image& image, double cx, double cy, int radius, const Rgb& colour) {
  int best = 1000;
  const int x0 = static_cast<int>(std::floor(cx)), y0 = static_cast<int>(std::floor(cy));
  for (int y = std::max(0, y0 - radius); y <= std::min(image.height - 1, y0 + radius); ++y)
    for (int x = std::max(0, x0 - radius); x <= std::min(image.width - 1, x0 + radius); ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      const int d = std::max({std::abs(p[0] - channel(colour.r)), std::abs(p[1] - channel(colour.g)),
                              std::abs(p[2] - channel(colour.b))});
      best = std::min(best, d);
    }
  return best;
}

int maxDifference(const Image& a, const Image& b) {
  int worst = 0;
  for (std::size_t i = 0; i < a.rgba.size(); ++i) worst = std::max(worst, std::abs(a.rgba[i] - b.rgba[i]));
  return worst;
}

class RenderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { renderer_ = std::make_unique<Renderer>(smallOptions()); }
  static void TearDownTestSuite() { renderer_.reset(); }
  static std::unique_ptr<Renderer> renderer_;
};
std::unique_ptr<Renderer> RenderTest::renderer_;

TEST_F(RenderTest, PngReadBackHasSizeBackgroundVehicleColoursAndGrid) {
  const Image image = renderer_->render(probeScene(), fixedView());
  const std::string path = (std::filesystem::temp_directory_path() / ("formations_render_probe_" + std::to_string(::getpid()) + ".png")).string();
  writePng(path, image);
  int w = 0, h = 0, n = 0;
  unsigned char* png = stbi_load(path.c_str(), &w, &h, &n, 3);
  ASSERT_NE(png, nullptr) << stbi_failure_reason();
  std::unique_ptr<unsigned char, void (*)(void*)> owner(png, stbi_image_free);
  ASSERT_EQ(w, kW);
  ASSERT_EQ(h, kH);
  EXPECT_EQ(n, 3);  // RGB: the alpha channel is dropped
  Image read;
  read.resize(w, h);
  for (int i = 0; i < w * h; ++i) {
    for (int c = 0; c < 3; ++c) read.rgba[4 * i + c] = png[3 * i + c];
    read.rgba[4 * i + 3] = 255;
    ASSERT_EQ(image.rgba[4 * i + 3], 255) << "alpha must be opaque at pixel " << i;
  }
  EXPECT_EQ(maxDifference(image, read), 0) << "PNG must round-trip losslessly";

  // Background: a pixel far from vehicles and 2+ pixels from every grid line is the ground colour.
  const Rgb ground = smallOptions().ground;
  const double bx = -17.5, by = 13.0;  // between lines (multiples of 5 m), away from vehicles
  const std::uint8_t* bg = read.pixel(static_cast<int>(columnOf(bx)), static_cast<int>(rowOf(by)));
  EXPECT_NEAR(bg[0], channel(ground.r), 1);
  EXPECT_NEAR(bg[1], channel(ground.g), 1);
  EXPECT_NEAR(bg[2], channel(ground.b), 1);

  // Each vehicle's colour (lit from above, so within a few levels) at its projected pixel.
  for (const Probe& p : kProbes) {
    EXPECT_LE(nearestColourDistance(read, columnOf(p.x), rowOf(p.y), 2, p.colour), 24)
        << "vehicle at (" << p.x << ", " << p.y << ") not found near pixel (" << columnOf(p.x) << ", " << rowOf(p.y)
        << ")";
  }

  // Grid: every vertical and horizontal line at multiples of 5 m is darker than the ground,
  // checked away from vehicles (at y = 13 m and x = -17.5 m).
  int lines = 0;
  for (double x = -25.0; x <= 25.0; x += kGrid) {
    const double c = columnOf(x);
    if (c < 1 || c > kW - 2) continue;
    const int row = static_cast<int>(rowOf(by));
    const int darkest = std::min({read.pixel(static_cast<int>(c - 0.5), row)[1], read.pixel(static_cast<int>(c), row)[1]});
    EXPECT_LE(darkest, channel(ground.g) - 12) << "no vertical grid line at x = " << x << " m";
    ++lines;
  }
  for (double y = -15.0; y <= 15.0; y += kGrid) {
    const double r = rowOf(y);
    if (r < 1 || r > kH - 2) continue;
    const int col = static_cast<int>(columnOf(bx));
    const int darkest = std::min({read.pixel(col, static_cast<int>(r - 0.5))[1], read.pixel(col, static_cast<int>(r))[1]});
    EXPECT_LE(darkest, channel(ground.g) - 12) << "no horizontal grid line at y = " << y << " m";
    ++lines;
  }
  EXPECT_GE(lines, 15);
  std::filesystem::remove(path);
}

TEST_F(RenderTest, LibraryProjectionMatchesIndependentTopDownMapping) {
  const CameraView view = fixedView();
  for (const Probe& p : kProbes) {
    const Point2 px = view.worldToPixel(p.x, p.y, 1.7, kW, kH);
    EXPECT_NEAR(px.x, columnOf(p.x), 1e-6);
    EXPECT_NEAR(px.y, rowOf(p.y), 1e-6);
  }
  EXPECT_DOUBLE_EQ(view.metresPerPixel(kH), kMpp);
}

TEST_F(RenderTest, SameSceneTwiceGivesIdenticalBytes) {
  const SceneSnapshot scene = test::makeScene(5, 3.0);
  CameraView view = fixedView();
  view.centerX = scene.vehicles[0].x - 8.0;
  view.centerY = scene.vehicles[0].y;
  view.halfHeight = 30.0;
  const Image a = renderer_->render(scene, view);
  const Image b = renderer_->render(scene, view);
  EXPECT_EQ(a.rgba, b.rgba);
  Renderer other(smallOptions());
  const Image c = other.render(scene, view);
  EXPECT_EQ(a.rgba, c.rgba) << "a second renderer must draw the same bytes";
  EXPECT_EQ(encodePng(a), encodePng(c));
}

TEST_F(RenderTest, NonFinitePosesAreSkippedAndTheRestIsDrawn) {
  SceneSnapshot scene = probeScene();
  VehicleDraw bad = scene.vehicles[0];
  bad.x = std::nan("");
  scene.vehicles.push_back(bad);
  bad.x = 1e300;
  bad.y = -1e300;
  scene.vehicles.push_back(bad);
  scene.trails.push_back({{{0.0, 0.0}, {std::nan(""), 1.0}, {3.0, 2.0}}, {0.2f, 0.2f, 0.2f}});
  scene.slots.push_back({std::nan(""), 0.0, 0.0, {1.0f, 0.0f, 0.0f}, 4.5, 1.8, VehicleKind::kCar});
  const Image image = renderer_->render(scene, fixedView());
  for (const Probe& p : kProbes) {
    EXPECT_LE(nearestColourDistance(image, columnOf(p.x), rowOf(p.y), 2, p.colour), 24);
  }
  Camera camera;
  const CameraView& view = camera.update(scene, 0.0, static_cast<double>(kW) / kH);
  EXPECT_TRUE(std::isfinite(view.centerX) && std::isfinite(view.halfHeight));
}

TEST_F(RenderTest, ObliqueViewDrawsVehiclesWhereTheyProject) {
  CameraView view = fixedView();
  view.style = ViewStyle::kOblique;
  view.halfHeight = 18.0;
  const SceneSnapshot scene = probeScene();
  const Image image = renderer_->render(scene, view);
  for (const VehicleDraw& v : scene.vehicles) {
    if (v.kind != VehicleKind::kCar) continue;  // aircraft fly above their ground point
    const Point2 p = view.worldToPixel(v.x, v.y, 0.8, kW, kH);
    EXPECT_LE(nearestColourDistance(image, p.x, p.y, 5, v.colour), 40) << "car at (" << v.x << ", " << v.y << ")";
  }
}

TEST_F(RenderTest, ContactLeaderHudAndScaleBarAreDrawn) {
  RendererOptions o = smallOptions();
  o.drawHud = true;
  o.drawScaleBar = true;
  Renderer renderer(o);
  SceneSnapshot scene = probeScene();
  scene.title = "probe";
  scene.contacts = 1;
  scene.vehicles[0].inContact = true;
  scene.vehicles[1].leader = true;
  const Image image = renderer.render(scene, fixedView());
  // A red contact ring surrounds vehicle 0.
  const Rgb red = contactColour();
  int redPixels = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      const double d = std::hypot(x + 0.5 - columnOf(kProbes[0].x), y + 0.5 - rowOf(kProbes[0].y));
      if (d < 25 && p[0] > 180 && p[1] < 80 && p[2] < 80) ++redPixels;
    }
  EXPECT_GT(redPixels, 20);
  (void)red;
  // A gold halo around the leader (vehicle 1).
  int gold = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      const double d = std::hypot(x + 0.5 - columnOf(kProbes[1].x), y + 0.5 - rowOf(kProbes[1].y));
      if (d < 25 && p[0] > 200 && p[1] > 150 && p[1] < 215 && p[2] < 90) ++gold;
    }
  EXPECT_GT(gold, 20);
  // HUD panel: dark pixels with light text in the top-left corner.
  int dark = 0, light = 0;
  for (int y = 10; y < 40; ++y)
    for (int x = 10; x < 60; ++x) {
      const std::uint8_t* p = image.pixel(x, y);
      if (p[0] < 100 && p[1] < 100 && p[2] < 100) ++dark;
      if (p[0] > 200 && p[1] > 200 && p[2] > 200) ++light;
    }
  EXPECT_GT(dark, 300);
  EXPECT_GT(light, 10);
  // Scale bar: near-black and white segments in the bottom-left corner.
  int barDark = 0;
  for (int y = kH - 25; y < kH - 5; ++y)
    for (int x = 10; x < 60; ++x) barDark += image.pixel(x, y)[0] < 60 ? 1 : 0;
  EXPECT_GT(barDark, 30);
}

TEST_F(RenderTest, EveryAntiAliasingModeDrawsTheSameScene) {
  const Image reference = renderer_->render(probeScene(), fixedView());
  for (AntiAliasing mode : {AntiAliasing::kNone, AntiAliasing::kMsaa, AntiAliasing::kSupersample}) {
    RendererOptions o = smallOptions();
    o.antiAliasing = mode;
    Renderer renderer(o);
    const Image image = renderer.render(probeScene(), fixedView());
    for (const Probe& p : kProbes) {
      EXPECT_LE(nearestColourDistance(image, columnOf(p.x), rowOf(p.y), 2, p.colour), 24)
          << "mode " << static_cast<int>(mode);
    }
    // Same picture up to edge pixels: the mean absolute difference is small.
    double sum = 0.0;
    for (std::size_t i = 0; i < image.rgba.size(); ++i) sum += std::abs(image.rgba[i] - reference.rgba[i]);
    EXPECT_LT(sum / static_cast<double>(image.rgba.size()), 2.0) << "mode " << static_cast<int>(mode);
  }
}

TEST(RenderBackends, EglMatchesOsMesaWithinAFewLevels) {
  RendererOptions o = smallOptions();
  const SceneSnapshot scene = test::makeScene(4, 2.0);
  CameraView view = fixedView();
  view.centerX = scene.vehicles[0].x - 10.0;
  view.halfHeight = 28.0;
  Image osmesa, egl;
  {
    Renderer r(o);
    osmesa = r.render(scene, view);
  }
  o.gl = GlBackend::kEgl;
  std::unique_ptr<Renderer> r;
  try {
    r = std::make_unique<Renderer>(o);
  } catch (const RenderError& e) {
    GTEST_SKIP() << "EGL does not initialise here: " << e.what();
  }
  egl = r->render(scene, view);
  ASSERT_EQ(egl.rgba.size(), osmesa.rgba.size());
  int worst = 0, differing = 0;
  for (std::size_t i = 0; i < egl.rgba.size(); ++i) {
    const int d = std::abs(egl.rgba[i] - osmesa.rgba[i]);
    worst = std::max(worst, d);
    differing += d > 2 ? 1 : 0;
  }
  EXPECT_LE(differing, static_cast<int>(egl.rgba.size() / 1000)) << "worst channel difference " << worst;
  EXPECT_NE(r->glDescription().find("EGL"), std::string::npos);
}

std::string messageOf(const RendererOptions& o) {
  try {
    Renderer r(o);
  } catch (const RenderError& e) {
    return e.what();
  }
  return "";
}

TEST(RenderErrors, MissingMeshNamesTheFile) {
  RendererOptions o = smallOptions();
  o.meshDir = "/nonexistent/meshes";
  const std::string message = messageOf(o);
  EXPECT_NE(message.find("/nonexistent/meshes/aircraft.obj"), std::string::npos) << message;
}

TEST(RenderErrors, MalformedMeshNamesTheFile) {
  const auto dir = std::filesystem::temp_directory_path() / ("formations_render_bad_meshes_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  for (const char* name : {"aircraft.obj", "car.obj"}) {
    std::FILE* f = std::fopen((dir / name).string().c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("# no faces\nv 0 0 0\n", f);
    std::fclose(f);
  }
  RendererOptions o = smallOptions();
  o.meshDir = dir.string();
  const std::string message = messageOf(o);
  EXPECT_NE(message.find((dir / "aircraft.obj").string()), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}

TEST(RenderErrors, MissingOrInvalidFontNamesTheFile) {
  RendererOptions o = smallOptions();
  o.fontPath = "/nonexistent/DejaVuSans.ttf";
  std::string message = messageOf(o);
  EXPECT_NE(message.find("/nonexistent/DejaVuSans.ttf"), std::string::npos) << message;
  o.fontPath = std::string(FORMATIONS_ASSETS_DIR) + "/meshes/car.obj";
  message = messageOf(o);
  EXPECT_NE(message.find("not a TrueType font"), std::string::npos) << message;
}

TEST(RenderErrors, BadOptionsAndViewsAreRejected) {
  RendererOptions o = smallOptions();
  o.width = 4;
  EXPECT_NE(messageOf(o).find("width and height"), std::string::npos);
  EXPECT_THROW(parseGlBackend("vulkan"), RenderError);
  EXPECT_EQ(parseGlBackend("egl"), GlBackend::kEgl);
  EXPECT_STREQ(toString(parseGlBackend("osmesa")), "osmesa");
  Renderer r(smallOptions());
  CameraView bad = fixedView();
  bad.halfHeight = 0.0;
  Image image;
  EXPECT_THROW(r.render(probeScene(), bad, image), RenderError);
}

}  // namespace
}  // namespace formations::render
