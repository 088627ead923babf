#include <formations/render/video.h>

#include "process.h"

#include <cstdio>
#include <filesystem>

namespace formations::render {

ToolResult makeVideo(const VideoOptions& options) {
  namespace fs = std::filesystem;
  ToolResult result;
  const std::string ffmpeg = findProgram(options.ffmpeg);
  if (ffmpeg.empty()) {
    result.status = ToolStatus::kToolMissing;
    result.message = "video skipped: '" + options.ffmpeg +
                     "' is not on PATH (install the Debian package ffmpeg); the PNG frames are in " +
                     (fs::path(options.dir) / "frames").string();
    return result;
  }
  const fs::path frames = fs::path(options.dir) / "frames";
  std::error_code ec;
  if (!fs::exists(frames / "frame_000000.png", ec)) {
    result.status = ToolStatus::kBadInput;
    result.message = "video skipped: no frames in " + frames.string() + " (expected frame_000000.png, …)";
    return result;
  }
  if (!(options.fps > 0.0)) {
    result.status = ToolStatus::kBadInput;
    result.message = "video skipped: VideoOptions::fps must be > 0";
    return result;
  }
  const fs::path output = fs::path(options.dir) / "run.mp4";
  const fs::path log = fs::path(options.dir) / "ffmpeg.log";
  fs::remove(log, ec);
  char fps[32];
  std::snprintf(fps, sizeof fps, "%.6g", options.fps);
  // yuv420p needs even dimensions; +faststart puts the index first for players and browsers.
  const std::vector<std::string> args{
      "-hide_banner", "-nostdin", "-y", "-framerate", fps, "-i", (frames / "frame_%06d.png").string(),
      "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-preset", options.preset,
      "-crf", std::to_string(options.crf), "-pix_fmt", "yuv420p", "-movflags", "+faststart",
      output.string()};
  std::string error;
  const int status = detail::runProcess(ffmpeg, args, log.string(), error);
  if (status != 0) {
    result.status = ToolStatus::kFailed;
    result.message = "ffmpeg failed (" + (error.empty() ? "exit status " + std::to_string(status) : error) +
                     "); see " + log.string();
    return result;
  }
  result.message = "video written: " + output.string();
  result.outputs.push_back(output.string());
  return result;
}

}  // namespace formations::render
