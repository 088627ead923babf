// External tools (gnuplot plots, ffmpeg video), font lookup and the progress line.
#include <formations/render/error.h>
#include <formations/render/font.h>
#include <formations/render/plots.h>
#include <formations/render/png_sequence_writer.h>
#include <formations/render/progress.h>
#include <formations/render/video.h>

#include <unistd.h>

#include <gtest/gtest.h>

#include <stb_image.h>

#include "external_tools.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace formations::render {
namespace {

namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("formations_tools_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Telemetry of a leader on a circle and two followers converging to their slots.
std::string writeTelemetry(const fs::path& dir) {
  const fs::path path = dir / "telemetry.csv";
  std::ofstream out(path);
  out << "step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta\n";
  for (int step = 0; step <= 200; ++step) {
    const double t = step * 0.05, a = 0.1 * t;
    out << step << ',' << t << ",leader,leader,static," << 50 * std::sin(a) << ',' << 50 * (1 - std::cos(a)) << ','
        << a << ",5,0.02,0,0,0,0,0\n";
    for (int i = 0; i < 2; ++i) {
      const double e = (1.0 + i) * std::exp(-0.5 * t);
      out << step << ',' << t << ",f" << i << ",follower," << (t < 3 ? "acquiring" : "static") << ','
          << 50 * std::sin(a) - 8 << ',' << 50 * (1 - std::cos(a)) + (i ? 6 : -6) << ',' << a << ",5,0.02," << t * 5
          << ",-8," << (i ? 6 : -6) << ',' << e << ',' << 0.3 * e << '\n';
    }
  }
  return path.string();
}

TEST(Plots, GnuplotWritesTheThreeFigures) {
  FORMATIONS_REQUIRE_TOOL(!findProgram("gnuplot").empty(), "gnuplot");
  const fs::path dir = scratch("plots");
  PlotOptions options;
  options.csvPath = writeTelemetry(dir);
  options.outDir = (dir / "plots").string();
  options.title = "test";
  options.width = 640;
  options.height = 400;
  const ToolResult result = makePlots(options);
  ASSERT_TRUE(result.ok()) << result.message;
  ASSERT_EQ(result.outputs.size(), 3u);
  for (const std::string& png : result.outputs) {
    int w = 0, h = 0, n = 0;
    ASSERT_TRUE(stbi_info(png.c_str(), &w, &h, &n)) << png;
    EXPECT_EQ(w, 640);
    EXPECT_EQ(h, 400);
  }
  EXPECT_TRUE(fs::exists(dir / "plots" / "plots.gp"));
  EXPECT_TRUE(fs::exists(dir / "plots" / "plot_data" / "f1.dat"));
  fs::remove_all(dir);
}

TEST(Plots, MalformedTelemetryNamesFileAndColumn) {
  FORMATIONS_REQUIRE_TOOL(!findProgram("gnuplot").empty(), "gnuplot");
  const fs::path dir = scratch("badcsv");
  {
    std::ofstream out(dir / "telemetry.csv");
    out << "step,t,id,role,mode,x,y,theta\n0,0,leader,leader,static,0,0,0\n";
  }
  PlotOptions options;
  options.csvPath = (dir / "telemetry.csv").string();
  options.outDir = dir.string();
  ToolResult result = makePlots(options);
  EXPECT_EQ(result.status, ToolStatus::kBadInput);
  EXPECT_NE(result.message.find("err_pos"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find(options.csvPath), std::string::npos) << result.message;
  {
    std::ofstream out(dir / "telemetry.csv");
    out << "step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta\n0,zero,f0,follower,static,0,0,0,0,0,0,0,0,0,0\n";
  }
  result = makePlots(options);
  EXPECT_EQ(result.status, ToolStatus::kBadInput);
  EXPECT_NE(result.message.find("line 2"), std::string::npos) << result.message;
  EXPECT_NE(result.message.find("'t'"), std::string::npos) << result.message;
  options.gnuplot = "formations-no-such-gnuplot";
  EXPECT_EQ(makePlots(options).status, ToolStatus::kToolMissing);
  fs::remove_all(dir);
}

TEST(Video, MissingFfmpegOrFramesIsAMessageNotAFailure) {
  const fs::path dir = scratch("novideo");
  VideoOptions options;
  options.dir = dir.string();
  options.ffmpeg = "formations-no-such-ffmpeg";
  ToolResult result = makeVideo(options);
  EXPECT_EQ(result.status, ToolStatus::kToolMissing);
  EXPECT_NE(result.message.find("ffmpeg"), std::string::npos);
  FORMATIONS_REQUIRE_TOOL(!findProgram("ffmpeg").empty(), "ffmpeg");
  options.ffmpeg = "ffmpeg";
  result = makeVideo(options);
  EXPECT_EQ(result.status, ToolStatus::kBadInput);
  EXPECT_NE(result.message.find("frame_000000.png"), std::string::npos) << result.message;
  fs::remove_all(dir);
}

TEST(Video, FfmpegAssemblesH264) {
  FORMATIONS_REQUIRE_TOOL(!findProgram("ffmpeg").empty() && !findProgram("ffprobe").empty(), "ffmpeg (with ffprobe)");
  const fs::path dir = scratch("video");
  {
    PngSequenceWriterOptions w;
    w.dir = dir.string();
    PngSequenceWriter writer(w);
    for (int k = 0; k < 12; ++k) {
      Image image;
      image.resize(63, 41);  // odd size: the helper pads to even for yuv420p
      for (std::size_t i = 0; i < image.rgba.size(); ++i) image.rgba[i] = static_cast<std::uint8_t>(i % 4 == 3 ? 255 : k * 20);
      writer.submit(std::move(image));
    }
    writer.finish();
  }
  VideoOptions options;
  options.dir = dir.string();
  options.fps = 12;
  const ToolResult result = makeVideo(options);
  ASSERT_TRUE(result.ok()) << result.message;
  ASSERT_EQ(result.outputs.size(), 1u);
  // Decoded back: every frame, H.264, the odd 63 × 41 padded to an even 64 × 42.
  const auto video = formations::testing::probeVideo(result.outputs[0]);
  ASSERT_TRUE(video.has_value()) << "ffprobe cannot read " << result.outputs[0];
  EXPECT_EQ(video->frames, 12);
  EXPECT_EQ(video->width, 64);
  EXPECT_EQ(video->height, 42);
  EXPECT_EQ(video->codec, "h264");
  fs::remove_all(dir);
}

TEST(Font, DefaultFontIsFoundAndOverridable) {
  const std::string font = findDefaultFont();
  EXPECT_TRUE(fs::exists(font)) << font;
  ::setenv("FORMATIONS_FONT", "/nonexistent/Font.ttf", 1);
  const std::string again = findDefaultFont();  // falls back to the system folders
  EXPECT_EQ(again, font);
  ::unsetenv("FORMATIONS_FONT");
  EXPECT_EQ(findProgram("/nonexistent/tool"), "");
  EXPECT_NE(findProgram("sh"), "");
}

TEST(Progress, LineHasCountsRateAndEta) {
  EXPECT_EQ(formatProgress(120, 600, 4.0), "frame 120/600 ( 20%)  30.0 fps  ETA 0:16");
  EXPECT_EQ(formatProgress(5, 0, 1.0), "frame 5  5.0 fps");
}

}  // namespace
}  // namespace formations::render
