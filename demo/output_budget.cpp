#include "output_budget.h"

#include <sys/statvfs.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <system_error>

namespace formations::demo {

OutputEstimate estimateOutput(std::int64_t steps, std::int64_t vehicles, std::int64_t every, std::int64_t frames,
                              int width, int height) {
  OutputEstimate e;
  const std::int64_t rowSteps = steps / std::max<std::int64_t>(1, every) + 2;  // step 0 and the last too
  e.telemetryRows = rowSteps * vehicles;
  e.frames = frames;
  e.telemetryBytes = static_cast<double>(e.telemetryRows) * kTelemetryRowBytes;
  e.frameBytes = static_cast<double>(frames) * static_cast<double>(width) * static_cast<double>(height) * kFrameBytesPerPixel;
  return e;
}

std::optional<std::uint64_t> parseByteCount(const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::size_t digits = 0;
  while (digits < text.size() && text[digits] >= '0' && text[digits] <= '9') ++digits;
  if (digits == 0 || digits > 15 || text.size() - digits > 1) return std::nullopt;
  std::uint64_t value = std::stoull(text.substr(0, digits)), scale = 1;
  if (digits < text.size()) {
    switch (text.back()) {
      case 'k': case 'K': scale = 1000ULL; break;
      case 'M': scale = 1000000ULL; break;
      case 'G': scale = 1000000000ULL; break;
      case 'T': scale = 1000000000000ULL; break;
      default: return std::nullopt;
    }
  }
  if (value > UINT64_MAX / scale) return std::nullopt;
  return value * scale;
}

std::string formatBytes(double bytes) {
  const char* units[] = {"B", "kB", "MB", "GB", "TB", "PB"};
  int u = 0;
  while (bytes >= 1000.0 && u < 5) {
    bytes /= 1000.0;
    ++u;
  }
  char text[32];
  std::snprintf(text, sizeof text, "%.3g %s", bytes, units[u]);
  return text;
}

std::optional<std::string> checkBudget(const OutputEstimate& estimate, std::uint64_t limit, const std::filesystem::path& folder,
                                       const BudgetAdvice& advice) {
  const double total = estimate.total();
  auto detail = [&] {
    std::string s = formatBytes(estimate.telemetryBytes) + " of telemetry (" + std::to_string(estimate.telemetryRows) + " rows)";
    if (estimate.frames > 0)
      s += " and " + formatBytes(estimate.frameBytes) + " of frames (" + std::to_string(estimate.frames) + " PNG)";
    return s;
  };
  if (total > static_cast<double>(limit))
    return "the run would write about " + formatBytes(total) + ": " + detail() + ", over --max-output-bytes " +
           formatBytes(static_cast<double>(limit)) + "; " + advice.overLimit;
  // The folder may not exist yet: ask its nearest existing parent's file system.
  std::error_code ec;
  std::filesystem::path at = std::filesystem::absolute(folder.empty() ? std::filesystem::path(".") : folder, ec);
  while (!std::filesystem::exists(at, ec) && at.has_parent_path() && at.parent_path() != at) at = at.parent_path();
  struct statvfs fs {};
  // A pseudo file system (procfs) has no blocks at all: the folder check says why it fails.
  if (::statvfs(at.c_str(), &fs) == 0 && fs.f_blocks > 0) {
    const double free = static_cast<double>(fs.f_bavail) * static_cast<double>(fs.f_frsize);
    if (total > free)
      return "the run would write about " + formatBytes(total) + " (" + detail() + ") but the file system of " +
             folder.string() + " has " + formatBytes(free) + " free; " + advice.overFreeSpace;
  }
  return std::nullopt;
}

}  // namespace formations::demo
