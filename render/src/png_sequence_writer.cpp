#include <formations/render/error.h>
#include <formations/render/png_sequence_writer.h>

#include "png_encoders.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>

namespace formations::render {
namespace {

// CPU time of the calling thread, s.
double threadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

}  // namespace

std::vector<std::uint8_t> encodePng(const Image& image, const PngOptions& options) {
  if (image.width <= 0 || image.height <= 0 ||
      image.rgba.size() != static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height) * 4u) {
    throw RenderError("encodePng: the image is empty or its size does not match width×height×4");
  }
  if (options.filter < -1 || options.filter > 4) {
    throw RenderError("PngOptions::filter must be -1 (best per row) or 0…4, got " + std::to_string(options.filter));
  }
  const std::uint8_t* pixels = image.rgba.data();
  int channels = 4;
  thread_local std::vector<std::uint8_t> rgb;  // reused per encoding thread
  if (options.dropAlpha) {
    const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
    rgb.resize(n * 3);
    const std::uint8_t* in = image.rgba.data();
    std::uint8_t* out = rgb.data();
    for (std::size_t i = 0; i < n; ++i, in += 4, out += 3) {
      out[0] = in[0];
      out[1] = in[1];
      out[2] = in[2];
    }
    pixels = rgb.data();
    channels = 3;
  }
  return options.deflate == PngDeflate::kZlib
             ? detail::encodePngZlib(pixels, image.width, image.height, channels, options.compressionLevel, options.filter)
             : detail::encodePngStb(pixels, image.width, image.height, channels, options.compressionLevel, options.filter);
}

void writePng(const std::string& path, const Image& image, const PngOptions& options) {
  const std::vector<std::uint8_t> png = encodePng(image, options);
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) throw RenderError("cannot open PNG file for writing: " + path);
  const bool ok = std::fwrite(png.data(), 1, png.size(), file) == png.size();
  if (std::fclose(file) != 0 || !ok) throw RenderError("cannot write PNG file: " + path);
}

PngSequenceWriter::PngSequenceWriter(const PngSequenceWriterOptions& options) : options_(options) {
  if (options_.dir.empty()) throw RenderError("PngSequenceWriterOptions::dir is empty");
  framesDir_ = (std::filesystem::path(options_.dir) / "frames").string();
  std::error_code ec;
  std::filesystem::create_directories(framesDir_, ec);
  if (ec || !std::filesystem::is_directory(framesDir_)) {
    throw RenderError("cannot create the frames folder " + framesDir_ + ": " + ec.message());
  }
  int threads = options_.threads > 0 ? options_.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::max(1, threads);
  options_.threads = threads;
  if (options_.queueDepth <= 0) options_.queueDepth = threads + 1;
  workers_.reserve(static_cast<std::size_t>(threads));
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { work(); });
}

PngSequenceWriter::~PngSequenceWriter() {
  try {
    finish();
  } catch (...) {
    // finish() reports errors to callers who ask; a destructor must not throw.
  }
}

std::string PngSequenceWriter::framePath(std::int64_t index) const {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06lld.png", static_cast<long long>(index));
  return (std::filesystem::path(framesDir_) / name).string();
}

std::int64_t PngSequenceWriter::submit(Image image) {
  if (image.width <= 0 || image.height <= 0) throw RenderError("PngSequenceWriter::submit: empty image");
  const auto start = std::chrono::steady_clock::now();
  std::unique_lock lock(mutex_);
  if (stopping_) throw RenderError("PngSequenceWriter::submit after finish()");
  freed_.wait(lock, [&] { return error_ || static_cast<int>(jobs_.size()) < options_.queueDepth; });
  if (error_) std::rethrow_exception(error_);
  stats_.blockedSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::int64_t index = next_++;
  jobs_.push_back({index, std::move(image)});
  queued_.notify_one();
  return index;
}

Image PngSequenceWriter::recycledImage() {
  std::lock_guard lock(mutex_);
  if (recycled_.empty()) return {};
  Image image = std::move(recycled_.back());
  recycled_.pop_back();
  return image;
}

void PngSequenceWriter::work() {
  for (;;) {
    Job job;
    {
      std::unique_lock lock(mutex_);
      queued_.wait(lock, [&] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
      ++busy_;
    }
    const auto start = std::chrono::steady_clock::now();
    const double cpuStart = threadCpuSeconds();
    std::exception_ptr failure;
    std::size_t bytes = 0;
    try {
      const std::vector<std::uint8_t> png = encodePng(job.image, options_.png);
      bytes = png.size();
      // Under a temporary name first: a frame that cannot be written whole (a full disk) never
      // appears under its final name.
      const std::string path = framePath(job.index), tmp = path + ".tmp";
      std::FILE* file = std::fopen(tmp.c_str(), "wb");
      if (file == nullptr) throw RenderError("cannot open frame for writing: " + tmp);
      const bool ok = std::fwrite(png.data(), 1, png.size(), file) == png.size();
      if (std::fclose(file) != 0 || !ok) {
        std::remove(tmp.c_str());
        throw RenderError("cannot write frame (disk full?): " + path);
      }
      std::error_code ec;
      std::filesystem::rename(tmp, path, ec);
      if (ec) {
        std::remove(tmp.c_str());
        throw RenderError("cannot rename frame " + tmp + " to " + path + ": " + ec.message());
      }
    } catch (...) {
      failure = std::current_exception();
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double cpuSeconds = threadCpuSeconds() - cpuStart;
    {
      std::lock_guard lock(mutex_);
      --busy_;
      if (failure && !error_) error_ = failure;
      if (!failure) {
        ++stats_.frames;
        stats_.bytes += bytes;
      }
      stats_.encodeSeconds += seconds;
      stats_.encodeCpuSeconds += cpuSeconds;
      if (recycled_.size() < static_cast<std::size_t>(options_.queueDepth + options_.threads)) {
        recycled_.push_back(std::move(job.image));
      }
    }
    freed_.notify_all();
  }
}

void PngSequenceWriter::finish() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  queued_.notify_all();
  for (std::thread& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
  std::lock_guard lock(mutex_);
  if (error_) {
    std::exception_ptr e = error_;
    error_ = nullptr;
    std::rethrow_exception(e);
  }
}

PngSequenceStats PngSequenceWriter::stats() const {
  std::lock_guard lock(mutex_);
  return stats_;
}

}  // namespace formations::render
