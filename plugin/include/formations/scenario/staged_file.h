#pragma once
/// @file
/// A file written under a temporary name and renamed when complete (telemetry.csv, events.csv),
/// so that a reader never sees a half-written file under the final name.
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <string>

namespace formations::scenario::detail {

/// Text appended to buffer() goes to `path`.tmp; close() flushes and renames it to `path`.
class StagedFile {
 public:
  /// Opens `path`.tmp for writing; throws std::runtime_error naming it if it cannot. The buffer
  /// is flushed by flushIfFull() once it holds `bufferBytes`.
  StagedFile(std::filesystem::path path, std::size_t bufferBytes);
  /// Without close() first (a failed run), removes `path`.tmp and leaves `path` as it was.
  ~StagedFile();
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;

  /// The text not yet written.
  std::string& buffer() noexcept { return buffer_; }
  /// Writes the buffer out once it holds the size given at construction.
  void flushIfFull() {
    if (buffer_.size() >= bufferBytes_) flush();
  }
  /// Flushes, closes and renames to the final name (on a write error: removes `path`.tmp and
  /// throws std::runtime_error). Safe to call twice.
  void close();
  /// False once closed.
  bool isOpen() const noexcept { return file_ != nullptr; }
  /// The final file name.
  const std::filesystem::path& path() const noexcept { return path_; }

 private:
  void flush();

  std::filesystem::path path_, tmp_;
  std::size_t bufferBytes_;
  std::FILE* file_ = nullptr;
  std::string buffer_;
};

}  // namespace formations::scenario::detail
