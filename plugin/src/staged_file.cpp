// Files under a temporary name until complete.
#include <formations/scenario/staged_file.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace formations::scenario::detail {
namespace {

std::string ioError(const std::string& what, const std::filesystem::path& path) {
  return what + " " + path.string() + ": " + std::strerror(errno);
}

}  // namespace

StagedFile::StagedFile(std::filesystem::path path, std::size_t bufferBytes) : path_(std::move(path)), bufferBytes_(bufferBytes) {
  tmp_ = path_;
  tmp_ += ".tmp";
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) throw std::runtime_error(ioError("cannot open for writing", tmp_));
}

StagedFile::~StagedFile() {
  // Not closed: the run failed, and its rows must not replace an earlier run's file.
  if (!file_) return;
  std::fclose(file_);
  file_ = nullptr;
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void StagedFile::flush() {
  if (!buffer_.empty() && std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
    throw std::runtime_error(ioError("cannot write", tmp_));
  buffer_.clear();
}

void StagedFile::close() {
  if (!file_) return;
  std::FILE* f = file_;
  try {
    flush();
  } catch (...) {
    file_ = nullptr;
    std::fclose(f);
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
    throw;
  }
  file_ = nullptr;
  std::error_code ec;
  if (std::fclose(f) != 0) {
    std::filesystem::remove(tmp_, ec);
    throw std::runtime_error(ioError("cannot close", tmp_));
  }
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_.string() + " to " + path_.string() + ": " + ec.message());
}

}  // namespace formations::scenario::detail
