// formation_demo's output folder (demo/run_folder.h) through the real binary: one run at a time,
// nothing replaced by a run that did not finish, summary.json's "interrupted" agreeing with the
// exit code however the run ended, and no files of an earlier run mixed in.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/types.h>
#include <sys/wait.h>

#include <cstdlib>
#include <string>
#include <thread>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// Two cars behind a straight leader for `duration` s.
std::string scenario(double duration, const std::string& name = "run folder") {
  Json j = twoCarsScenario(duration);
  j["name"] = name;
  return j.dump();
}

bool has(const DemoResult& r, const std::string& text) { return r.err.find(text) != std::string::npos; }

// Waits until the run's stderr holds `text` (at most 120 s).
void waitFor(const fs::path& dir, const std::string& text) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (readFile(dir / "demo.stderr").find(text) == std::string::npos && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

// A complete earlier run in dir/run: its telemetry and summary as written.
struct Earlier {
  std::string telemetry, summary;
};
Earlier earlierRun(const TempDir& dir) {
  writeFile(dir.path() / "short.json", scenario(1.0, "earlier"));
  const DemoResult r = runDemo({"short.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return {readFile(dir.path() / "run" / "telemetry.csv"), readFile(dir.path() / "run" / "summary.json")};
}

void expectUnchanged(const TempDir& dir, const Earlier& e) {
  EXPECT_EQ(readFile(dir.path() / "run" / "telemetry.csv"), e.telemetry);
  EXPECT_EQ(readFile(dir.path() / "run" / "summary.json"), e.summary);
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "partial")) << "no staging left behind";
}

TEST(RunFolder, ASecondRunOnABusyFolderRefusesAndTouchesNothing) {
  TempDir dir;
  writeFile(dir.path() / "long.json", scenario(3.6e6, "first"));
  DemoProcess first({"long.json", "--out", "run", "--no-render", "--telemetry-every", "1000000"}, dir.path(), dir.path());
  waitFor(dir.path(), " steps/s");

  const fs::path second = dir.path() / "second";
  fs::create_directories(second);
  writeFile(second / "short.json", scenario(1.0, "second"));
  const DemoResult r = runDemo({"short.json", "--out", (dir.path() / "run").string(), "--no-render"}, second);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(has(r, "is in use by another run (pid " + std::to_string(first.pid()))) << r.err;
  EXPECT_TRUE(has(r, (dir.path() / "run").string())) << r.err;

  first.sendSignal(SIGINT);
  const DemoResult f = first.wait();
  EXPECT_EQ(f.exitCode, 130) << f.err;
  // Only the first run's rows: every line has 15 fields and the steps never go back.
  const std::vector<Row> rows = readTelemetry(dir.path() / "run" / "telemetry.csv");
  ASSERT_FALSE(rows.empty());
  for (std::size_t k = 1; k < rows.size(); ++k) EXPECT_GE(rows[k].step, rows[k - 1].step);
  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_EQ(s["scenario"], "first");
  EXPECT_EQ(s["interrupted"], true);
}

TEST(RunFolder, AFramePathInTheWayRefusesBeforeReplacingAnything) {
  TempDir dir;
  const Earlier e = earlierRun(dir);
  fs::create_directories(dir.path() / "run" / "frames" / "frame_000003.png");
  writeFile(dir.path() / "s.json", scenario(2.0, "second"));
  const DemoResult r = runDemo({"s.json", "--out", "run", "--width", "64", "--height", "48", "--frames-only"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(has(r, "frame_000003.png is a folder where the run writes a file")) << r.err;
  expectUnchanged(dir, e);

  // frames/ as a file: the same.
  fs::remove_all(dir.path() / "run" / "frames");
  writeFile(dir.path() / "run" / "frames", "not a folder");
  const DemoResult f = runDemo({"s.json", "--out", "run", "--width", "64", "--height", "48", "--frames-only"}, dir.path());
  EXPECT_EQ(f.exitCode, 2) << f.err;
  EXPECT_TRUE(has(f, "frames is not a folder where the run writes a folder")) << f.err;
  expectUnchanged(dir, e);
}

TEST(RunFolder, ARunThatFailsMidwayLeavesTheEarlierFilesAlone) {
  // A full disk: a 40 kB file size limit (SIGXFSZ ignored, so write() fails with EFBIG) that
  // the first large frame exceeds, while the telemetry still sits in its buffer.
  TempDir dir;
  const Earlier e = earlierRun(dir);
  writeFile(dir.path() / "s.json", scenario(2.0, "second"));
  const std::string command = "cd '" + dir.path().string() + "' && ulimit -f 80 && trap '' XFSZ && exec '" +
                              std::string(FORMATIONS_DEMO_EXE) +
                              "' s.json --out run --width 2560 --height 1440 --frames-only > demo.stdout 2> demo.stderr";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const std::string err = readFile(dir.path() / "demo.stderr");
  EXPECT_EQ(WEXITSTATUS(status), 1) << err;
  EXPECT_NE(err.find("this run's outputs were discarded"), std::string::npos) << err;
  expectUnchanged(dir, e);
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "frames")) << "no frame of the failed run";
}

TEST(RunFolder, ASignalWhileLoadingFromAFifoGives130AndWritesNothing) {
  TempDir dir;
  const Earlier e = earlierRun(dir);
  const fs::path fifo = dir.path() / "scenario.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  DemoProcess p({"scenario.fifo", "--out", "run", "--no-render"}, dir.path(), dir.path());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // blocked opening the FIFO
  p.sendSignal(SIGINT);
  const DemoResult r = p.wait();
  EXPECT_EQ(r.exitCode, 130) << r.err;
  EXPECT_TRUE(has(r, "interrupted by SIGINT during loading the scenario; nothing written")) << r.err;
  expectUnchanged(dir, e);
}

TEST(RunFolder, ASignalDuringTheFixedCamerasPrePassIsHonoured) {
  // The fixed camera drives the whole run (1.2e7 steps) once before the first frame: seconds.
  TempDir dir;
  const Earlier e = earlierRun(dir);
  writeFile(dir.path() / "long.json", scenario(2e5));
  DemoProcess p({"long.json", "--out", "run", "--camera", "fixed", "--width", "64", "--height", "48", "--every", "1000000",
                 "--telemetry-every", "1000000"},
                dir.path(), dir.path());
  waitFor(dir.path(), "fixed camera: pre-pass step");
  const auto signalled = std::chrono::steady_clock::now();
  p.sendSignal(SIGINT);
  const DemoResult r = p.wait();
  const double after = std::chrono::duration<double>(std::chrono::steady_clock::now() - signalled).count();
  EXPECT_EQ(r.exitCode, 130) << r.err;
  EXPECT_TRUE(has(r, "interrupted by SIGINT during the fixed camera's pre-pass; nothing written")) << r.err;
  EXPECT_LT(after, 5.0) << "the pass stops at the signal (it takes 10 s or more to the end)";
  expectUnchanged(dir, e);
}

// A fake ffmpeg: writes a few bytes as the video, says so, then takes its time.
void fakeFfmpeg(const fs::path& bin, const fs::path& marker) {
  fs::create_directories(bin);
  writeFile(bin / "ffmpeg", "#!/bin/sh\nfor a; do last=\"$a\"; done\necho partial > \"$last\"\ntouch '" + marker.string() +
                                "'\nsleep 2\nexit 0\n");
  ASSERT_EQ(::chmod((bin / "ffmpeg").c_str(), 0755), 0);
}

void expectVideoPhaseSignal(int signo) {
  TempDir dir;
  const fs::path bin = dir.path() / "bin", marker = dir.path() / "ffmpeg.started";
  fakeFfmpeg(bin, marker);
  writeFile(dir.path() / "s.json", scenario(1.0));
  DemoProcess p({"s.json", "--out", "run", "--width", "64", "--height", "48", "--video"}, dir.path(), dir.path(),
                {"PATH=" + bin.string() + ":/usr/bin:/bin"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(marker) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  p.sendSignal(signo);
  const DemoResult r = p.wait();
  EXPECT_EQ(r.exitCode, 128 + signo) << r.err;
  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_EQ(s["interrupted"], true) << "summary.json agrees with the exit code";
  EXPECT_EQ(s["steps"], 60) << "the simulation itself was complete";
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "run.mp4")) << "no partial video under the final name";
  EXPECT_TRUE(fs::exists(dir.path() / "run" / "run.partial.mp4"));
  EXPECT_TRUE(has(r, "the partial video is " + (fs::path("run") / "run.partial.mp4").string())) << r.err;
}

TEST(RunFolder, SigintDuringTheVideoIsReportedAsAnInterrupt) { expectVideoPhaseSignal(SIGINT); }
TEST(RunFolder, SigtermDuringTheVideoIsReportedAsAnInterrupt) { expectVideoPhaseSignal(SIGTERM); }

TEST(RunFolder, ARunWithoutFramesRemovesTheFramesOfAnEarlierRun) {
  TempDir dir;
  writeFile(dir.path() / "s.json", scenario(1.0));
  const DemoResult rendered =
      runDemo({"s.json", "--out", "run", "--width", "64", "--height", "48", "--frames-only"}, dir.path());
  ASSERT_EQ(rendered.exitCode, 0) << rendered.err;
  ASSERT_TRUE(fs::exists(dir.path() / "run" / "frames" / "frame_000009.png"));
  writeFile(dir.path() / "run" / "frames" / "notes.txt", "the user's own file");

  const DemoResult r = runDemo({"s.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(has(r, "removed 10 frames in " + (fs::path("run") / "frames").string() + " of an earlier run")) << r.err;
  std::size_t frames = 0;
  for (const auto& entry : fs::directory_iterator(dir.path() / "run" / "frames"))
    frames += entry.path().extension() == ".png";
  EXPECT_EQ(frames, 0u);
  EXPECT_EQ(readFile(dir.path() / "run" / "frames" / "notes.txt"), "the user's own file");
}

TEST(RunFolder, ARenderingRunLeavesCompleteFramesAndNoTemporaries) {
  TempDir dir;
  writeFile(dir.path() / "s.json", scenario(1.0));
  const DemoResult r = runDemo({"s.json", "--out", "run", "--width", "64", "--height", "48", "--frames-only"}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::size_t frames = 0;
  for (const auto& entry : fs::directory_iterator(dir.path() / "run" / "frames")) {
    EXPECT_EQ(entry.path().extension(), ".png") << entry.path();
    ++frames;
  }
  EXPECT_EQ(frames, 10u);
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "partial"));
  EXPECT_TRUE(has(r, "frames: " + (fs::path("run") / "frames" / "frame_000000.png").string()) ||
              r.out.find("frames: " + (fs::path("run") / "frames" / "frame_000000.png").string()) != std::string::npos)
      << r.out;
}

TEST(DemoInput, AMissingMeshFileIsWarnedAbout) {
  TempDir dir;
  Json j = Json::parse(scenario(0.5));
  j["vehicle_types"]["car"]["mesh"] = "nope.obj";
  writeFile(dir.path() / "s.json", j.dump());
  const DemoResult r = runDemo({"s.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(has(r, "warning: s.json: vehicle_types.car.mesh: no file \"nope.obj\"")) << r.err;
  EXPECT_TRUE(has(r, "drawn with the built-in car mesh")) << r.err;
  j["vehicle_types"]["car"]["mesh"] = "car.obj";  // shipped in assets/meshes
  writeFile(dir.path() / "s.json", j.dump());
  const DemoResult ok = runDemo({"s.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_FALSE(has(ok, "warning")) << ok.err;
}

TEST(DemoInput, AFolderAsTheScenarioSaysSo) {
  TempDir dir;
  fs::create_directories(dir.path() / "scenes");
  const DemoResult r = runDemo({"scenes", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(has(r, "scenes: (file): is a folder, not a scenario file")) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run"));
}

// Output budget (demo/output_budget.h): 6e8 steps of three vehicles' rows, about 170 bytes each.
TEST(OutputBudget, AHugeRunIsRefusedBeforeAnythingIsWritten) {
  TempDir dir;
  writeFile(dir.path() / "huge.json", scenario(1e7));
  const DemoResult r = runDemo({"huge.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  // (6e8 steps + step 0 + the last) × 3 vehicles, counted here.
  EXPECT_TRUE(has(r, "huge.json: the run would write about 306 GB: 306 GB of telemetry (1800000006 rows)")) << r.err;
  EXPECT_TRUE(has(r, "over --max-output-bytes 10 GB")) << r.err;
  EXPECT_TRUE(has(r, "--telemetry-every N")) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run")) << "refused before the folder is made";
}

TEST(OutputBudget, FewerRowsOrALargerLimitLiftIt) {
  TempDir dir;
  writeFile(dir.path() / "s.json", scenario(1.0));
  // 62 row steps × 3 vehicles × 170 B = 31.6 kB.
  const DemoResult small = runDemo({"s.json", "--out", "run", "--no-render", "--max-output-bytes", "30k"}, dir.path());
  EXPECT_EQ(small.exitCode, 2) << small.err;
  EXPECT_TRUE(has(small, "about 31.6 kB")) << small.err;
  EXPECT_EQ(runDemo({"s.json", "--out", "run", "--no-render", "--max-output-bytes", "32k"}, dir.path()).exitCode, 0);
  EXPECT_EQ(runDemo({"s.json", "--out", "run", "--no-render", "--max-output-bytes", "30k", "--telemetry-every", "2"}, dir.path())
                .exitCode,
            0);
  const DemoResult bad = runDemo({"s.json", "--out", "run", "--no-render", "--max-output-bytes", "10X"}, dir.path());
  EXPECT_EQ(bad.exitCode, 2) << bad.err;
  EXPECT_TRUE(has(bad, "--max-output-bytes: must be a whole number of bytes, optionally with k, M, G or T, got '10X'")) << bad.err;

  // The huge run, thinned, starts (and is stopped).
  writeFile(dir.path() / "huge.json", scenario(1e7));
  DemoProcess p({"huge.json", "--out", "huge", "--no-render", "--telemetry-every", "1000000"}, dir.path(), dir.path());
  waitFor(dir.path(), " steps/s");
  p.sendSignal(SIGINT);
  EXPECT_EQ(p.wait().exitCode, 130);
}

TEST(OutputBudget, MoreThanTheFreeSpaceIsRefused) {
  TempDir dir;
  struct statvfs fs {};
  ASSERT_EQ(::statvfs(dir.path().c_str(), &fs), 0);
  const double free = static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
  if (free > 306e9) GTEST_SKIP() << "more than the 306 GB the run needs is free here";
  writeFile(dir.path() / "huge.json", scenario(1e7));
  const DemoResult r = runDemo({"huge.json", "--out", "run", "--no-render", "--max-output-bytes", "1000T"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_TRUE(has(r, "free; choose another --out")) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run"));
}

}  // namespace
