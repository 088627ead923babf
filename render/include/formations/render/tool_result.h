#pragma once
/// @file
/// The outcome of running an external tool (ffmpeg, gnuplot).
#include <string>
#include <vector>

namespace formations::render {

/// How an external tool run ended.
enum class ToolStatus {
  kOk,           ///< outputs written
  kToolMissing,  ///< the program is not on PATH; nothing was attempted
  kBadInput,     ///< the input files are missing or malformed (the message names file and field)
  kFailed,       ///< the tool ran and failed (the message names its log file)
};

/// The outcome of makeVideo() or makePlots(). A missing tool is an expected outcome, not an
/// error, so these helpers report through this value and never throw.
struct ToolResult {
  ToolStatus status = ToolStatus::kOk;  ///< how it ended
  std::string message;                  ///< one line for the user
  std::vector<std::string> outputs;     ///< files written

  /// True when the outputs were written.
  bool ok() const { return status == ToolStatus::kOk; }
};

/// The full path of `program` if it is an executable on PATH (or is itself a path to one), else "".
std::string findProgram(const std::string& program);

}  // namespace formations::render
