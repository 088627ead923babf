#pragma once
/// @file
/// PNG encoding (stb_image_write) and numbered PNG sequences written on worker threads.
#include <formations/render/image.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace formations::render {

/// Which deflate implementation stb_image_write uses.
enum class PngDeflate {
  kZlib,  ///< zlib's, through stb's STBIW_ZLIB_COMPRESS hook (fast, smaller files)
  kStb,   ///< stb's own (slow: a simple hash-chain matcher with fixed Huffman codes)
};

/// stb_image_write PNG settings. The defaults were measured on 1280×720 frames of this renderer
/// (tests/render/bench_render.cpp, BM_EncodePng, one thread): zlib level 1 with no filter takes
/// about 6.6 ms for 161 KiB, stb's defaults (own deflate, level 8, best filter per row) about
/// 59 ms for 168 KiB, and stb's own deflate at its fastest (level 5, no filter) 19 ms. Higher
/// zlib levels or filters save 10–20 % of the bytes for 1.6–5× the time.
struct PngOptions {
  PngDeflate deflate = PngDeflate::kZlib;  ///< deflate implementation
  int compressionLevel = 1;  ///< zlib: 0–9; stb: stbi_write_png_compression_level (clamped to ≥ 5)
  int filter = 0;            ///< stbi_write_force_png_filter: -1 best per row, 0 none, 1 sub, 2 up, 3 avg, 4 Paeth
  bool dropAlpha = true;     ///< write RGB (the renderer's alpha is always opaque)
};

/// Encodes `image` as PNG bytes; thread-safe. stb's settings are process-wide, so calls with
/// different settings are serialised; calls with equal settings run in parallel.
std::vector<std::uint8_t> encodePng(const Image& image, const PngOptions& options = {});
/// Encodes `image` and writes it to `path`; throws RenderError naming the path on failure.
void writePng(const std::string& path, const Image& image, const PngOptions& options = {});

/// Settings of a PngSequenceWriter.
struct PngSequenceWriterOptions {
  std::string dir;   ///< output folder; frames go to DIR/frames/frame_000000.png, …
  int threads = 0;   ///< encoding threads; 0 uses the hardware concurrency
  int queueDepth = 0;  ///< frames waiting at most before submit() blocks; 0 uses threads + 1
  PngOptions png{};  ///< encoder settings
};

/// Totals of a PngSequenceWriter.
struct PngSequenceStats {
  std::int64_t frames = 0;     ///< frames written
  std::uint64_t bytes = 0;     ///< PNG bytes written
  double encodeSeconds = 0.0;  ///< encoding and writing time summed over the workers, s
  double encodeCpuSeconds = 0.0;  ///< CPU time of the workers' encoding and writing (thread clocks), s
  double blockedSeconds = 0.0;  ///< time submit() waited for a free queue slot, s
};

/// Writes numbered PNG frames on worker threads so that rendering overlaps encoding. Frame i
/// always goes to frame_%06d.png with i counted from 0 in submit() order, so names and bytes
/// are deterministic whatever the thread timing.
class PngSequenceWriter {
 public:
  /// Creates DIR/frames and starts the workers; throws RenderError naming the folder.
  explicit PngSequenceWriter(const PngSequenceWriterOptions& options);
  /// Waits for the queued frames (errors are dropped here; call finish() to see them).
  ~PngSequenceWriter();
  PngSequenceWriter(const PngSequenceWriter&) = delete;
  PngSequenceWriter& operator=(const PngSequenceWriter&) = delete;

  /// Queues `image` as the next frame and returns its index; blocks while the queue is full.
  /// Rethrows (as RenderError) the first failure of a worker.
  std::int64_t submit(Image image);
  /// An image whose allocation can be reused (one whose frame has been written), or an empty one.
  Image recycledImage();
  /// Waits until every queued frame is on disk and stops the workers; rethrows the first failure.
  /// Safe to call twice.
  void finish();
  /// The path of frame `index`: DIR/frames/frame_%06d.png.
  std::string framePath(std::int64_t index) const;
  /// The folder the frames go to, DIR/frames.
  const std::string& framesDir() const { return framesDir_; }
  /// Totals so far.
  PngSequenceStats stats() const;

 private:
  struct Job {
    std::int64_t index;
    Image image;
  };
  void work();

  PngSequenceWriterOptions options_;
  std::string framesDir_;
  mutable std::mutex mutex_;
  std::condition_variable queued_, freed_;
  std::deque<Job> jobs_;
  std::vector<Image> recycled_;
  std::vector<std::thread> workers_;
  std::exception_ptr error_;
  std::int64_t next_ = 0;
  int busy_ = 0;
  bool stopping_ = false;
  PngSequenceStats stats_;
};

}  // namespace formations::render
