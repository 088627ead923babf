// formation_demo's frames, plots and video, through the real binary: PNGs read back with
// stb_image, frame counts, determinism, bad render flags, missing tools, interruption.
#include "demo_process.h"
#include "external_tools.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#define STB_IMAGE_IMPLEMENTATION
#include <stb_image.h>

#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// Three cars behind a leader that drives straight, then turns; a vee → line switch at 5 m.
std::string carScenario(double duration = 2.0) {
  Json j = Json::parse(R"({
    "name": "render small",
    "dt": 0.016666666666666666,
    "duration": 2,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3,
                              "mesh": "car.obj"}},
    "leader": {"type": "car", "pose": [0, 0, 0],
               "controller": {"kind": "script", "segments": [[1, 10, 0], [1, 10, 0.03]]}},
    "formations": {"vee": [[-8, 6], [-8, -6], [-16, 12]], "line": [[-8, 0], [-16, 0], [-24, 0]]},
    "followers": [{"type": "car"}, {"type": "car"}, {"type": "car"}],
    "schedule": [{"at": 0, "formation": "vee"}, {"at": 5, "formation": "line", "over": 10}]
  })");
  j["duration"] = duration;
  return j.dump(2);
}

/// A PNG read back with stb_image as RGB.
struct Png {
  int width = 0, height = 0, channels = 0;
  std::vector<unsigned char> rgb;
  bool ok = false;
  const unsigned char* at(int x, int y) const { return rgb.data() + (static_cast<std::size_t>(y) * width + x) * 3; }
};

Png readPng(const fs::path& file) {
  Png p;
  unsigned char* data = stbi_load(file.c_str(), &p.width, &p.height, &p.channels, 3);
  if (!data) return p;
  std::unique_ptr<unsigned char, void (*)(void*)> owner(data, stbi_image_free);
  p.rgb.assign(data, data + static_cast<std::size_t>(p.width) * p.height * 3);
  p.ok = true;
  return p;
}

std::vector<fs::path> framesIn(const fs::path& run) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(run / "frames", ec)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string frameName(int k) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06d.png", k);
  return name;
}

bool onPath(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', start), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(start, end - start)) / program;
    if (end > start && ::access(candidate.c_str(), X_OK) == 0) return true;
    start = end + 1;
  }
  return false;
}

// Small frames keep every run well under a second.
const std::vector<std::string> kSmall = {"--width", "160", "--height", "96"};

std::vector<std::string> args(std::vector<std::string> a, const std::vector<std::string>& more = kSmall) {
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

TEST(DemoRender, FramesAreValidPngsOfTheRequestedSize) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(2.0));
  const DemoResult r = runDemo(args({"small.json", "--out", "run", "--fps", "5", "--frames-only"}), dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::vector<fs::path> frames = framesIn(dir.path() / "run");
  ASSERT_EQ(frames.size(), 10u) << "2 s at 5 frames/s";
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(frames[static_cast<std::size_t>(k)].filename(), frameName(k));
    const Png png = readPng(frames[static_cast<std::size_t>(k)]);
    ASSERT_TRUE(png.ok) << frames[static_cast<std::size_t>(k)] << ": " << stbi_failure_reason();
    EXPECT_EQ(png.width, 160);
    EXPECT_EQ(png.height, 96);
    EXPECT_EQ(png.channels, 3) << "RGB: the renderer's alpha is always opaque";
    // Something is drawn on the ground: the image has many distinct colours.
    std::set<unsigned> colours;
    for (int i = 0; i < png.width * png.height; ++i) {
      const unsigned char* c = png.rgb.data() + 3 * i;
      colours.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
    EXPECT_GT(colours.size(), 50u) << "frame " << k;
  }
  // --frames-only: neither plots nor a video.
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "plots"));
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "run.mp4"));
  // The demo says where the frames are.
  EXPECT_NE(r.out.find("frames: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(frameName(0)), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(frameName(9)), std::string::npos) << r.out;
}

struct CountCase {
  double duration;
  std::vector<std::string> flags;
  std::size_t frames;
};

class DemoRenderCount : public ::testing::TestWithParam<CountCase> {};

TEST_P(DemoRenderCount, FrameCountIsDurationTimesFps) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(GetParam().duration));
  std::vector<std::string> a = {"small.json", "--out", "run", "--frames-only"};
  a.insert(a.end(), GetParam().flags.begin(), GetParam().flags.end());
  const DemoResult r = runDemo(args(a, {"--width", "32", "--height", "32"}), dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::vector<fs::path> frames = framesIn(dir.path() / "run");
  EXPECT_EQ(frames.size(), GetParam().frames);
  if (!frames.empty()) {
    EXPECT_EQ(frames.back().filename(), frameName(static_cast<int>(GetParam().frames) - 1));
  }
}

INSTANTIATE_TEST_SUITE_P(
    Rates, DemoRenderCount,
    ::testing::Values(CountCase{2.0, {}, 20},                  // the default 10 frames/s
                      CountCase{1.0, {"--fps", "24"}, 24},     // not a divisor of the 60 Hz step rate
                      CountCase{1.05, {"--fps", "10"}, 11},    // frames at t = 0, 0.1, ..., 1.0 < 1.05 s
                      CountCase{0.5, {"--fps", "120"}, 60},    // faster than the simulation: steps repeat
                      CountCase{2.0, {"--every", "30"}, 4},    // steps 0, 30, 60, 90 of 120
                      CountCase{2.0, {"--every", "7"}, 18}));  // ceil(120 / 7)

TEST(DemoRender, SameScenarioTwiceGivesIdenticalFrameAndTelemetryBytes) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(1.5));
  const DemoResult a = runDemo(args({"small.json", "--out", "a", "--frames-only"}), dir.path());
  const DemoResult b = runDemo(args({"small.json", "--out", "b", "--frames-only"}), dir.path());
  ASSERT_EQ(a.exitCode, 0) << a.err;
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const std::vector<fs::path> fa = framesIn(dir.path() / "a"), fb = framesIn(dir.path() / "b");
  ASSERT_EQ(fa.size(), 15u);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t k = 0; k < fa.size(); ++k) {
    EXPECT_EQ(fa[k].filename(), fb[k].filename());
    EXPECT_TRUE(readFile(fa[k]) == readFile(fb[k])) << "frame " << k << " differs between two runs";
  }
  // Frames do change as the team moves.
  EXPECT_FALSE(readFile(fa.front()) == readFile(fa.back()));
  // And the same run's telemetry is byte-identical too.
  const std::string ta = readFile(dir.path() / "a" / "telemetry.csv"), tb = readFile(dir.path() / "b" / "telemetry.csv");
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_TRUE(ta == tb) << "telemetry differs between two rendered runs";
}

TEST(DemoRender, BadRenderFlagsExitWith2NamingFlagAndValidValues) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(0.5));
  const std::vector<std::pair<std::vector<std::string>, std::vector<std::string>>> cases = {
      {{"--camera", "sideways"}, {"--camera", "sideways", "follow", "overview", "fixed", "chase-3d"}},
      {{"--camera=chase"}, {"--camera", "chase-3d"}},
      {{"--gl", "vulkan"}, {"--gl", "vulkan", "osmesa", "egl"}},
      {{"--width", "0"}, {"--width", "'0'", "[16, 8192]"}},
      {{"--width", "wide"}, {"--width", "wide"}},
      {{"--width", "640px"}, {"--width", "640px"}},
      {{"--height", "100000"}, {"--height", "[16, 8192]"}},
      {{"--fps", "0"}, {"--fps", "(0, 240]"}},
      {{"--fps", "nan"}, {"--fps"}},
      {{"--fps", "-5"}, {"--fps"}},
      {{"--every", "0"}, {"--every", "[1, 1000000]"}},
      {{"--every", "3", "--fps", "10"}, {"--every", "--fps"}},
      {{"--frames-only", "--video"}, {"--frames-only", "--video"}},
      {{"--frames-only", "--plots"}, {"--frames-only", "--plots"}},
      {{"--no-render", "--video"}, {"--video", "--no-render"}},
      {{"--frames-only=yes"}, {"--frames-only", "takes no value"}},
  };
  for (const auto& [flags, expected] : cases) {
    std::vector<std::string> a = {"small.json", "--out", "run"};
    a.insert(a.end(), flags.begin(), flags.end());
    const DemoResult r = runDemo(a, dir.path());
    std::string shown;
    for (const auto& f : flags) shown += f + " ";
    EXPECT_EQ(r.exitCode, 2) << shown << "\n" << r.err;
    for (const std::string& text : expected) EXPECT_NE(r.err.find(text), std::string::npos) << shown << ": no '" << text << "' in\n" << r.err;
    EXPECT_FALSE(fs::exists(dir.path() / "run")) << shown << ": nothing is written on a usage error";
  }
}

TEST(DemoRender, EveryCameraModeRenders) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(0.5));
  for (const std::string camera : {"follow", "overview", "fixed", "follow-3d", "overview-3d", "fixed-3d", "chase-3d"}) {
    const DemoResult r =
        runDemo({"small.json", "--out", camera, "--frames-only", "--camera", camera, "--width", "64", "--height", "48"}, dir.path());
    ASSERT_EQ(r.exitCode, 0) << camera << "\n" << r.err;
    const std::vector<fs::path> frames = framesIn(dir.path() / camera);
    ASSERT_EQ(frames.size(), 5u) << camera;
    EXPECT_TRUE(readPng(frames.back()).ok) << camera;
  }
}

TEST(DemoRender, PlotsAndVideoByDefaultWhereTheToolsExist) {
  FORMATIONS_REQUIRE_TOOL(onPath("gnuplot"), "gnuplot");
  FORMATIONS_REQUIRE_TOOL(onPath("ffmpeg") && onPath("ffprobe"), "ffmpeg (with ffprobe)");
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(1.0));
  const DemoResult r = runDemo(args({"small.json", "--out", "run"}), dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const fs::path run = dir.path() / "run";
  EXPECT_EQ(framesIn(run).size(), 10u);
  for (const char* plot : {"err_pos.png", "err_theta.png", "paths.png"}) {
    const Png png = readPng(run / "plots" / plot);
    EXPECT_TRUE(png.ok) << plot;
    EXPECT_GT(png.width, 100) << plot;
  }
  EXPECT_NE(r.out.find("plots: "), std::string::npos) << r.out;
  // The video decodes to the frames: 10 of them (1 s at the default 10 per second), 160 × 96.
  const auto video = probeVideo((run / "run.mp4").string());
  ASSERT_TRUE(video.has_value()) << "ffprobe cannot read run.mp4";
  EXPECT_EQ(video->frames, 10);
  EXPECT_EQ(video->width, 160);
  EXPECT_EQ(video->height, 96);
  EXPECT_EQ(video->codec, "h264");
  EXPECT_NE(r.out.find("video: "), std::string::npos) << r.out;
}

TEST(DemoRender, WithoutFfmpegOrGnuplotTheRunStillSucceeds) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(0.5));
  // An empty PATH: neither tool can be found (the demo itself is started by its full path).
  const DemoResult r = runDemo(args({"small.json", "--out", "run", "--video", "--plots"}), dir.path(), std::nullopt,
                               {"PATH=" + (dir.path() / "no_tools").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("video skipped"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("install the Debian package ffmpeg"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("plots skipped"), std::string::npos) << r.err;
  EXPECT_EQ(framesIn(dir.path() / "run").size(), 5u) << "the frames are there";
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "run.mp4"));
}

TEST(DemoRender, NoRenderWritesNoFramesButPlotsOnRequest) {
  FORMATIONS_REQUIRE_TOOL(onPath("gnuplot"), "gnuplot");
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(0.5));
  const DemoResult a = runDemo({"small.json", "--out", "a", "--no-render"}, dir.path());
  ASSERT_EQ(a.exitCode, 0) << a.err;
  EXPECT_FALSE(fs::exists(dir.path() / "a" / "frames"));
  EXPECT_FALSE(fs::exists(dir.path() / "a" / "plots"));
  const DemoResult b = runDemo({"small.json", "--out", "b", "--no-render", "--plots"}, dir.path());
  ASSERT_EQ(b.exitCode, 0) << b.err;
  EXPECT_FALSE(fs::exists(dir.path() / "b" / "frames"));
  EXPECT_TRUE(readPng(dir.path() / "b" / "plots" / "paths.png").ok);
}

TEST(DemoRender, ARerunReplacesTheFramesOfALongerRun) {
  TempDir dir;
  writeFile(dir.path() / "long.json", carScenario(2.0));
  writeFile(dir.path() / "short.json", carScenario(0.5));
  ASSERT_EQ(runDemo(args({"long.json", "--out", "run", "--frames-only"}), dir.path()).exitCode, 0);
  ASSERT_EQ(framesIn(dir.path() / "run").size(), 20u);
  ASSERT_EQ(runDemo(args({"short.json", "--out", "run", "--frames-only"}), dir.path()).exitCode, 0);
  EXPECT_EQ(framesIn(dir.path() / "run").size(), 5u) << "no stale frames for ffmpeg to pick up";
}

TEST(DemoRender, ContactsAreHighlightedInRed) {
  TempDir dir;
  Json j = Json::parse(carScenario(1.0));
  j["formations"]["vee"][0] = Json::array({-8, 1});  // two 4 m x 2 m cars 1 m apart sideways
  j["formations"]["vee"][1] = Json::array({-8, 0});
  j["allow_overlapping_slots"] = true;  // the testing aid: such slots are refused otherwise
  j["schedule"] = Json::array({Json{{"at", 0}, {"formation", "vee"}}});
  writeFile(dir.path() / "crash.json", j.dump());
  const DemoResult r = runDemo({"crash.json", "--out", "run", "--frames-only", "--width", "320", "--height", "180"}, dir.path());
  EXPECT_EQ(r.exitCode, 3) << r.err;
  const std::vector<fs::path> frames = framesIn(dir.path() / "run");
  ASSERT_EQ(frames.size(), 10u);
  // A later frame (contacts are found one substep after the poses are written): strong red pixels.
  const Png png = readPng(frames.back());
  ASSERT_TRUE(png.ok);
  int red = 0;
  for (int y = 0; y < png.height; ++y)
    for (int x = 0; x < png.width; ++x) {
      const unsigned char* c = png.at(x, y);
      red += c[0] > 170 && c[1] < 90 && c[2] < 90;
    }
  EXPECT_GT(red, 20) << "contact rings and tints";
  // The same scene without the overlap has none.
  writeFile(dir.path() / "apart.json", carScenario(1.0));
  ASSERT_EQ(runDemo({"apart.json", "--out", "apart", "--frames-only", "--width", "320", "--height", "180"}, dir.path()).exitCode, 0);
  const Png apart = readPng(framesIn(dir.path() / "apart").back());
  int apartRed = 0;
  for (int y = 0; y < apart.height; ++y)
    for (int x = 0; x < apart.width; ++x) {
      const unsigned char* c = apart.at(x, y);
      apartRed += c[0] > 170 && c[1] < 90 && c[2] < 90;
    }
  EXPECT_EQ(apartRed, 0);
}

TEST(DemoRender, EglBackendRendersOrFailsClearly) {
  TempDir dir;
  writeFile(dir.path() / "small.json", carScenario(0.5));
  const DemoResult r = runDemo(args({"small.json", "--out", "run", "--frames-only", "--gl", "egl"}), dir.path());
  if (r.exitCode == 0) {
    EXPECT_EQ(framesIn(dir.path() / "run").size(), 5u);
  } else {
    EXPECT_EQ(r.exitCode, 1) << r.err;
    EXPECT_NE(r.err.find("cannot render"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--gl osmesa"), std::string::npos) << r.err;
  }
}

TEST(DemoRender, InterruptedRunLeavesCompleteFrames) {
  TempDir dir;
  writeFile(dir.path() / "long.json", carScenario(3600.0));
  DemoProcess p(args({"long.json", "--out", "run"}), dir.path(), dir.path());
  // Frames go to run/partial/ until the run commits (demo/run_folder.h).
  const fs::path fifth = dir.path() / "run" / "partial" / "frames" / frameName(5);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  std::error_code ec;
  while (!fs::exists(fifth, ec) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  p.sendSignal(SIGINT);
  const DemoResult r = p.wait();
  EXPECT_EQ(r.exitCode, 130) << r.err;
  EXPECT_NE(r.err.find("interrupted: no plots or video"), std::string::npos) << r.err;
  const std::vector<fs::path> frames = framesIn(dir.path() / "run");
  ASSERT_GE(frames.size(), 6u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].filename(), frameName(static_cast<int>(k))) << "no gaps";
    EXPECT_TRUE(readPng(frames[k]).ok) << frames[k] << " is a complete PNG";
  }
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "run.mp4"));
}

}  // namespace
