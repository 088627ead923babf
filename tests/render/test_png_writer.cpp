// PNG encoding and the threaded PNG sequence writer: names, order, content, determinism, errors.
#include <formations/render/error.h>
#include <formations/render/png_sequence_writer.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <gtest/gtest.h>

#include <stb_image.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

namespace formations::render {
namespace {

namespace fs = std::filesystem;

// A distinct, position-dependent test pattern for frame `k`.
Image pattern(int k, int w = 96, int h = 64) {
  Image image;
  image.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      std::uint8_t* p = image.rgba.data() + (static_cast<std::size_t>(y) * w + x) * 4;
      p[0] = static_cast<std::uint8_t>((x * 3 + k * 17) & 255);
      p[1] = static_cast<std::uint8_t>((y * 5 + k * 29) & 255);
      p[2] = static_cast<std::uint8_t>(((x ^ y) + k) & 255);
      p[3] = 255;
    }
  return image;
}

std::vector<std::uint8_t> readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Decodes PNG bytes to RGBA.
Image decode(const std::vector<std::uint8_t>& png) {
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load_from_memory(png.data(), static_cast<int>(png.size()), &w, &h, &n, 4);
  Image image;
  if (data == nullptr) return image;
  image.resize(w, h);
  std::copy(data, data + image.rgba.size(), image.rgba.begin());
  stbi_image_free(data);
  return image;
}

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("formations_png_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

TEST(PngEncoding, EverySettingDecodesToTheSamePixels) {
  const Image image = pattern(3);
  for (PngDeflate deflate : {PngDeflate::kZlib, PngDeflate::kStb})
    for (int filter : {-1, 0, 1, 2, 3, 4})
      for (bool dropAlpha : {true, false}) {
        PngOptions options;
        options.deflate = deflate;
        options.filter = filter;
        options.dropAlpha = dropAlpha;
        options.compressionLevel = deflate == PngDeflate::kZlib ? 1 : 5;
        const Image back = decode(encodePng(image, options));
        ASSERT_EQ(back.rgba, image.rgba) << "deflate " << static_cast<int>(deflate) << " filter " << filter;
      }
  PngOptions bad;
  bad.filter = 7;
  EXPECT_THROW(encodePng(image, bad), RenderError);
  EXPECT_THROW(encodePng(Image{}), RenderError);
}

TEST(PngSequenceWriter, WritesNumberedFramesInSubmitOrderWithTheirContent) {
  const fs::path dir = scratch("order");
  PngSequenceWriterOptions options;
  options.dir = dir.string();
  options.threads = 3;
  constexpr int kFrames = 14;
  {
    PngSequenceWriter writer(options);
    for (int k = 0; k < kFrames; ++k) {
      Image image = writer.recycledImage();  // reused allocations must not leak old content
      image = pattern(k);
      EXPECT_EQ(writer.submit(std::move(image)), k);
    }
    writer.finish();
    EXPECT_EQ(writer.stats().frames, kFrames);
    EXPECT_EQ(writer.framePath(7), (dir / "frames" / "frame_000007.png").string());
  }
  for (int k = 0; k < kFrames; ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "frame_%06d.png", k);
    const Image back = decode(readFile((dir / "frames" / name).string()));
    ASSERT_EQ(back.rgba, pattern(k).rgba) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "frames" / "frame_000014.png"));
  fs::remove_all(dir);
}

TEST(PngSequenceWriter, AFrameThatCannotBeWrittenWholeNeverAppearsUnderItsName) {
  // A full disk, made in a child process with a 4 KiB file size limit: the first frame fits,
  // the second (noise, which PNG cannot shrink) does not.
  const fs::path dir = scratch("full");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);  // write() then fails with EFBIG instead of killing us
    const rlimit limit{4096, 4096};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    PngSequenceWriterOptions options;
    options.dir = dir.string();
    options.threads = 1;
    int code = 1;
    try {
      PngSequenceWriter writer(options);
      writer.submit(pattern(0, 16, 16));
      Image noise = pattern(1, 256, 256);
      std::uint32_t x = 12345;
      for (auto& byte : noise.rgba) {
        x = x * 1664525u + 1013904223u;
        byte = static_cast<std::uint8_t>(x >> 24);
      }
      writer.submit(std::move(noise));
      writer.finish();
      code = 4;  // no error: the limit did not bite
    } catch (const RenderError&) {
      code = 0;
    }
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "the second frame must fail to write";
  EXPECT_EQ(decode(readFile((dir / "frames" / "frame_000000.png").string())).rgba, pattern(0, 16, 16).rgba);
  EXPECT_FALSE(fs::exists(dir / "frames" / "frame_000001.png")) << "a truncated frame under its final name";
  for (const auto& entry : fs::directory_iterator(dir / "frames"))
    EXPECT_NE(entry.path().extension(), ".tmp") << entry.path();
  fs::remove_all(dir);
}

TEST(PngSequenceWriter, OutputBytesDoNotDependOnThreads) {
  std::vector<std::vector<std::uint8_t>> runs[2];
  for (int run = 0; run < 2; ++run) {
    const fs::path dir = scratch("threads" + std::to_string(run));
    PngSequenceWriterOptions options;
    options.dir = dir.string();
    options.threads = run == 0 ? 1 : 4;
    PngSequenceWriter writer(options);
    for (int k = 0; k < 6; ++k) writer.submit(pattern(k, 200, 120));
    writer.finish();
    for (int k = 0; k < 6; ++k) runs[run].push_back(readFile(writer.framePath(k)));
    fs::remove_all(dir);
  }
  EXPECT_EQ(runs[0], runs[1]);
}

TEST(PngSequenceWriter, ReportsAnUnwritableFolder) {
  const fs::path file = fs::temp_directory_path() / ("formations_png_not_a_dir_" + std::to_string(::getpid()));
  { std::ofstream(file.string()) << "x"; }
  PngSequenceWriterOptions options;
  options.dir = (file / "run").string();
  try {
    PngSequenceWriter writer(options);
    FAIL() << "a folder under a file cannot be created";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find(options.dir), std::string::npos) << e.what();
  }
  fs::remove(file);
  EXPECT_THROW(writePng("/nonexistent/dir/x.png", pattern(0)), RenderError);
}

}  // namespace
}  // namespace formations::render
