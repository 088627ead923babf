#include "run_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <set>
#include <system_error>

namespace formations::demo {
namespace {

namespace fs = std::filesystem;

constexpr const char* kLockFile = ".lock";
constexpr const char* kStaging = "partial";
// Files of a run at the top of its folder.
const char* const kTopFiles[] = {"telemetry.csv", "events.csv", "summary.json", "run.mp4", "run.partial.mp4",
                                 "ffmpeg.log"};
// What the plots tool writes into plots/ (render/src/plots.cpp).
const std::set<std::string> kPlotFiles = {"err_pos.png", "err_theta.png", "paths.png", "plots.gp", "gnuplot.log", "plot_data"};

bool isPlotFile(const std::string& name) { return kPlotFiles.count(name) > 0; }

bool present(const fs::path& p) {
  std::error_code ec;
  return fs::symlink_status(p, ec).type() != fs::file_type::not_found && !ec;
}

// Removes the run's own files (those `ours` accepts) from `dir`, and `dir` itself when that
// leaves it empty; returns how many were removed.
std::size_t removeOurs(const fs::path& dir, bool (*ours)(const std::string&)) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  std::size_t removed = 0;
  std::vector<fs::path> doomed;
  for (const auto& entry : fs::directory_iterator(dir, ec))
    if (ours(entry.path().filename().string())) doomed.push_back(entry.path());
  for (const fs::path& p : doomed) {
    fs::remove_all(p, ec);
    if (ec) throw std::runtime_error("cannot remove " + p.string() + " of an earlier run: " + ec.message());
    ++removed;
  }
  if (fs::is_empty(dir, ec)) fs::remove(dir, ec);
  return removed;
}

void moveInto(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::rename(from, to, ec);
  if (ec) throw std::runtime_error("cannot move " + from.string() + " to " + to.string() + ": " + ec.message());
}

// Moves the staged folder `from` (frames/ or plots/) to `to` after removing the earlier run's
// files there; other files in `to` stay.
void mergeFolder(const fs::path& from, const fs::path& to, bool (*ours)(const std::string&)) {
  removeOurs(to, ours);
  if (!present(to)) return moveInto(from, to);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(from, ec)) moveInto(entry.path(), to / entry.path().filename());
}

}  // namespace

bool isFrameFile(const std::string& name) {
  return name.size() == 16 && name.rfind("frame_", 0) == 0 && name.compare(12, 4, ".png") == 0 &&
         std::all_of(name.begin() + 6, name.begin() + 12, [](char c) { return c >= '0' && c <= '9'; });
}

RunFolder::RunFolder(fs::path out) : out_(std::move(out)), staging_(out_ / kStaging) {
  std::error_code ec;
  fs::create_directories(out_, ec);
  if (ec || !fs::is_directory(out_))
    throw RunFolderError("cannot create output folder " + out_.string() + ": " +
                         (ec ? ec.message() : std::string("exists and is not a folder")));
  const fs::path lock = out_ / kLockFile;
  lockFd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lockFd_ < 0)
    throw RunFolderError("output folder " + out_.string() + " is not writable: cannot open " + lock.string() + ": " +
                         std::strerror(errno));
  if (::flock(lockFd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char pid[32] = {};
    const ssize_t n = ::pread(lockFd_, pid, sizeof pid - 1, 0);
    ::close(lockFd_);
    lockFd_ = -1;
    std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : std::string();
    holder.erase(std::remove(holder.begin(), holder.end(), '\n'), holder.end());
    if (err == EWOULDBLOCK)
      throw RunFolderError("output folder " + out_.string() + " is in use by another run" +
                           (holder.empty() ? std::string() : " (pid " + holder + ")") +
                           "; nothing was written: wait for it to end or choose another --out");
    throw RunFolderError("cannot lock output folder " + out_.string() + ": " + std::strerror(err));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(lockFd_, 0) != 0 || ::pwrite(lockFd_, pid.data(), pid.size(), 0) < 0) {
    // The pid is only a courtesy for the message above.
  }

  // Paths the run writes must be free for files (or folders) of the right kind.
  auto inTheWay = [&](const fs::path& p, bool wantFolder) {
    if (!present(p)) return;
    const bool folder = fs::is_directory(p, ec);
    if (folder != wantFolder)
      throw RunFolderError("output folder " + out_.string() + ": " + p.string() + " is " +
                           (folder ? "a folder" : "not a folder") + " where the run writes " +
                           (wantFolder ? "a folder" : "a file") + "; remove it or choose another --out");
  };
  for (const char* name : kTopFiles) inTheWay(out_ / name, false);
  inTheWay(out_ / "frames", true);
  inTheWay(out_ / "plots", true);
  for (const auto& entry : fs::directory_iterator(out_ / "frames", ec))
    if (isFrameFile(entry.path().filename().string())) inTheWay(entry.path(), false);

  fs::remove_all(staging_, ec);
  if (ec) throw RunFolderError("cannot clear " + staging_.string() + " (left by an earlier run): " + ec.message());
  fs::create_directories(staging_, ec);
  if (ec) throw RunFolderError("output folder " + out_.string() + " is not writable: " + ec.message());
}

RunFolder::~RunFolder() {
  if (!committed_) discard();
  if (lockFd_ >= 0) ::close(lockFd_);  // releases the flock
}

fs::path RunFolder::shown(const fs::path& staged) const {
  const fs::path rel = staged.lexically_relative(staging_);
  if (rel.empty() || *rel.begin() == "..") return staged;
  return out_ / rel;
}

std::vector<std::string> RunFolder::commit() {
  std::vector<std::string> removed;
  std::error_code ec;
  // Files first, then the folders; telemetry.csv, events.csv and summary.json (always staged)
  // replace the earlier ones by rename, so each is whole at every moment.
  for (const char* name : kTopFiles) {
    const fs::path from = staging_ / name, to = out_ / name;
    if (present(from)) {
      moveInto(from, to);
    } else if (present(to)) {
      fs::remove(to, ec);
      if (ec) throw std::runtime_error("cannot remove " + to.string() + " of an earlier run: " + ec.message());
      if (std::string(name) != "ffmpeg.log") removed.push_back(to.string());
    }
  }
  const struct {
    const char* folder;
    bool (*ours)(const std::string&);
    const char* what;
  } folders[] = {{"frames", isFrameFile, "frames"}, {"plots", isPlotFile, "plot files"}};
  for (const auto& f : folders) {
    const fs::path from = staging_ / f.folder, to = out_ / f.folder;
    if (present(from)) {
      mergeFolder(from, to, f.ours);
    } else if (const std::size_t n = removeOurs(to, f.ours); n > 0) {
      removed.push_back(std::to_string(n) + " " + f.what + " in " + to.string());
    }
  }
  // Anything else staged (nothing today) goes to the top as well.
  for (const auto& entry : fs::directory_iterator(staging_, ec)) moveInto(entry.path(), out_ / entry.path().filename());
  fs::remove_all(staging_, ec);
  committed_ = true;
  return removed;
}

void RunFolder::discard() noexcept {
  if (discarded_) return;
  discarded_ = true;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

}  // namespace formations::demo
