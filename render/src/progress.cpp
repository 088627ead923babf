#include <formations/render/progress.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace formations::render {

std::string formatProgress(std::int64_t done, std::int64_t total, double elapsedSeconds) {
  const double fps = elapsedSeconds > 0.0 ? static_cast<double>(done) / elapsedSeconds : 0.0;
  char buffer[128];
  if (total > 0) {
    const double fraction = static_cast<double>(done) / static_cast<double>(total);
    const double eta = fps > 0.0 ? static_cast<double>(total - done) / fps : 0.0;
    const long long s = std::llround(std::max(0.0, eta));
    std::snprintf(buffer, sizeof buffer, "frame %lld/%lld (%3.0f%%)  %.1f fps  ETA %lld:%02lld",
                  static_cast<long long>(done), static_cast<long long>(total), 100.0 * fraction, fps, s / 60, s % 60);
  } else {
    std::snprintf(buffer, sizeof buffer, "frame %lld  %.1f fps", static_cast<long long>(done), fps);
  }
  return buffer;
}

}  // namespace formations::render
