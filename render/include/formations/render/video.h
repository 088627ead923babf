#pragma once
/// @file
/// Assembling a PNG sequence into an H.264 video with ffmpeg.
#include <formations/render/tool_result.h>

#include <string>

namespace formations::render {

/// Settings of makeVideo().
struct VideoOptions {
  std::string dir;               ///< run folder: reads DIR/frames/frame_%06d.png, writes DIR/run.mp4
  double fps = 30.0;             ///< output frame rate, frames/s
  int crf = 20;                  ///< x264 constant rate factor (lower is better, 18–28 typical)
  std::string preset = "veryfast";  ///< x264 preset
  std::string ffmpeg = "ffmpeg";    ///< program name or path
};

/// Runs ffmpeg (H.264, yuv420p, even size, +faststart) to make DIR/run.mp4; its output goes to
/// DIR/ffmpeg.log. Returns kToolMissing with a clear message when ffmpeg is not installed.
ToolResult makeVideo(const VideoOptions& options);

}  // namespace formations::render
