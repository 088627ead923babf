#pragma once
/// @file
/// formation_check's golden files: FNV-1a 64-bit hashes of a run's telemetry.csv, the whole file
/// and each vehicle's rows in a fixed number of blocks of steps, so that a mismatch names the
/// vehicles and the first span of time where the telemetry changed.
///
/// Format (text, one record per line, `#` starts a comment line):
///
///     formations-golden 1
///     scenario <name>                      the scenario's "name"
///     steps <N>                            steps of the run (telemetry steps 0..N)
///     rows <R>                             telemetry rows (header not counted)
///     block_steps <B>                      steps per block: block b holds steps [b·B, (b+1)·B)
///     telemetry <16 hex digits>            FNV-1a 64 of telemetry.csv, every byte
///     vehicle <id> <16 hex digits> ...     per block, FNV-1a 64 of that vehicle's lines ('\n' included)
#include "scenario_check.h"

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace formations::demo {

/// FNV-1a 64 offset basis (the FNV specification, draft-eastlake-fnv).
inline constexpr std::uint64_t kFnv64Basis = 0xcbf29ce484222325ULL;
/// FNV-1a 64 prime, 2^40 + 2^8 + 0xb3.
inline constexpr std::uint64_t kFnv64Prime = 0x100000001b3ULL;

/// Continues an FNV-1a 64 hash `h` over `bytes`: for each byte, h = (h xor byte)·prime mod 2^64.
constexpr std::uint64_t fnv1a64(std::string_view bytes, std::uint64_t h = kFnv64Basis) noexcept {
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= kFnv64Prime;
  }
  return h;
}

/// Blocks a golden file splits the steps into (fewer for runs of fewer steps).
inline constexpr std::int64_t kGoldenBlocks = 32;

/// A bad golden file: names the file, the line and what would be valid (formation_check exits 2).
class GoldenError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The hashes of one telemetry file.
struct TelemetryDigest {
  std::string scenario;           ///< scenario name
  std::int64_t steps = 0;         ///< steps of the run
  std::int64_t rows = 0;          ///< rows, header not counted
  std::int64_t blockSteps = 1;    ///< steps per block
  std::uint64_t file = kFnv64Basis;  ///< FNV-1a 64 of every byte of telemetry.csv
  /// A vehicle's block hashes, in the order its first row appears.
  struct Vehicle {
    std::string id;                    ///< `leader`, `f0`, ...
    std::vector<std::uint64_t> blocks; ///< one per block
  };
  std::vector<Vehicle> vehicles;  ///< vehicles with rows
  std::vector<double> blockStart; ///< t of the first row of each block, s (this run's telemetry; empty from a file)
  std::vector<double> blockEnd;   ///< t of the last row of each block, s
};

/// Steps per block for a run of `steps` steps: ceil((steps + 1) / kGoldenBlocks), at least 1.
std::int64_t goldenBlockSteps(std::int64_t steps) noexcept;
/// Reads telemetry.csv `file` of a run of `steps` steps of scenario `scenario` and hashes it;
/// throws std::runtime_error naming the file if it cannot be read or a row is malformed.
TelemetryDigest digestTelemetry(const std::filesystem::path& file, const std::string& scenario, std::int64_t steps);
/// Writes `digest` to `file` atomically (temp name, then rename), with comment lines saying how
/// to regenerate it (`regenerate`, a command line); throws std::runtime_error naming the file.
void writeGolden(const std::filesystem::path& file, const TelemetryDigest& digest, const std::string& regenerate);
/// Reads a golden file; throws GoldenError naming the file, the line and what would be valid.
TelemetryDigest readGolden(const std::filesystem::path& file);
/// The differences of `actual` from `golden` (read from `goldenFile`) as golden failures: one
/// per vehicle whose rows differ, at the first differing block; one for a different scenario,
/// run length or vehicle set; none when the file hashes agree.
std::vector<Failure> compareGolden(const TelemetryDigest& golden, const TelemetryDigest& actual,
                                   const std::filesystem::path& goldenFile);
/// `h` as 16 lower-case hex digits.
std::string hex64(std::uint64_t h);

}  // namespace formations::demo
