#pragma once
/// @file
/// formation_demo's output budget: an estimate, before the run, of the bytes it will write
/// (telemetry rows and PNG frames), refused past --max-output-bytes (default 10 GB) or past the
/// free space of the output folder's file system, so that a long scenario cannot fill a disk.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

namespace formations::demo {

/// Default --max-output-bytes: 10 GB.
inline constexpr std::uint64_t kDefaultMaxOutputBytes = 10'000'000'000ULL;
/// Typical bytes of one telemetry row (15 fields; about 165 measured on a moving team).
inline constexpr double kTelemetryRowBytes = 170.0;
/// Typical PNG bytes per frame pixel (0.10 measured at 1280×720).
inline constexpr double kFrameBytesPerPixel = 0.15;

/// What a run will write, estimated from its sizes.
struct OutputEstimate {
  std::int64_t telemetryRows = 0;  ///< rows of telemetry.csv
  std::int64_t frames = 0;         ///< PNG frames
  double telemetryBytes = 0.0;     ///< bytes, about
  double frameBytes = 0.0;         ///< bytes, about
  double total() const noexcept { return telemetryBytes + frameBytes; }
};

/// The estimate for `steps` steps with rows of `vehicles` vehicles every `every` steps (step 0
/// and the last always), and `frames` frames of width × height pixels.
OutputEstimate estimateOutput(std::int64_t steps, std::int64_t vehicles, std::int64_t every, std::int64_t frames,
                              int width, int height);

/// Parses --max-output-bytes: a whole number of bytes, optionally with a suffix k, M, G or T
/// (powers of 1000). std::nullopt for anything else.
std::optional<std::uint64_t> parseByteCount(const std::string& text);

/// "12.3 GB" (powers of 1000, three significant digits).
std::string formatBytes(double bytes);

/// How a tool's user writes less, in the budget's messages: formation_demo's flags by default.
struct BudgetAdvice {
  /// What lets a run over the limit go ahead.
  std::string overLimit = "fewer telemetry rows (--telemetry-every N, --telemetry-vehicles LIST), fewer frames (--fps, "
                          "--every, --no-render) or a larger --max-output-bytes BYTES allow it";
  /// What a run over the free space can do.
  std::string overFreeSpace = "choose another --out or write less (--telemetry-every N, --no-render)";
};

/// A message naming the estimate and what lifts the limit when `estimate` is over `limit`, or
/// over the free space of the file system that holds `folder` (its nearest existing parent);
/// std::nullopt when the run fits.
std::optional<std::string> checkBudget(const OutputEstimate& estimate, std::uint64_t limit, const std::filesystem::path& folder,
                                       const BudgetAdvice& advice = {});

}  // namespace formations::demo
