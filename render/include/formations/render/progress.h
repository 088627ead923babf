#pragma once
/// @file
/// A progress line for long renders (the caller prints it).
#include <cstdint>
#include <string>

namespace formations::render {

/// "frame 120/600 (20%)  31.4 fps  ETA 0:15" after `done` of `total` frames in `elapsed` s
/// (total ≤ 0 leaves out the percentage and the ETA).
std::string formatProgress(std::int64_t done, std::int64_t total, double elapsedSeconds);

}  // namespace formations::render
