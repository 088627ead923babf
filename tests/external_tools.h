#pragma once
// Tests that need the external programs setup installs (gnuplot; ffmpeg with ffprobe): a missing
// one fails the test, unless FORMATIONS_ALLOW_MISSING_TOOLS=1 in the environment says to skip
// it (a machine set up without them on purpose). And a video read back with ffprobe.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

namespace formations::testing {

inline bool allowMissingTools() {
  const char* v = std::getenv("FORMATIONS_ALLOW_MISSING_TOOLS");
  return v != nullptr && std::string(v) == "1";
}

/// In a test body: fails (or, with FORMATIONS_ALLOW_MISSING_TOOLS=1, skips) unless `found`.
#define FORMATIONS_REQUIRE_TOOL(found, program)                                                               \
  do {                                                                                                        \
    if (!(found)) {                                                                                           \
      if (::formations::testing::allowMissingTools()) GTEST_SKIP() << program << " is not installed";         \
      FAIL() << program << " is not installed (scripts/setup.sh installs it; FORMATIONS_ALLOW_MISSING_TOOLS=1 " \
                           "skips the tests that need it)";                                                   \
    }                                                                                                         \
  } while (0)

/// A video stream as ffprobe decodes it.
struct VideoInfo {
  int width = 0, height = 0;
  long frames = 0;  ///< frames decoded (ffprobe -count_frames)
  std::string codec;
};

/// The first video stream of `file`, decoded frame by frame by ffprobe; nullopt if it cannot.
inline std::optional<VideoInfo> probeVideo(const std::string& file) {
  const std::string command = "ffprobe -v error -select_streams v:0 -count_frames -show_entries "
                              "stream=codec_name,width,height,nb_read_frames -of csv=p=0 '" + file + "' 2>/dev/null";
  std::FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return std::nullopt;
  std::array<char, 256> buf{};
  std::string out;
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), pipe)) out += buf.data();
  if (::pclose(pipe) != 0) return std::nullopt;
  // codec_name,width,height,nb_read_frames
  VideoInfo v;
  char codec[64] = {};
  if (std::sscanf(out.c_str(), "%63[^,],%d,%d,%ld", codec, &v.width, &v.height, &v.frames) != 4) return std::nullopt;
  v.codec = codec;
  return v;
}

}  // namespace formations::testing
