#pragma once
/// @file
/// formation_demo's output folder: one run at a time (an flock on DIR/.lock), every output
/// written first into DIR/partial/, and moved into DIR only when the run commits (it ended, or
/// was interrupted, with complete files). A failed run leaves the earlier run's files as they
/// were; a committed run also removes the outputs of an earlier run that it did not make
/// (frames, plots, video), so the folder never mixes two runs.
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace formations::demo {

/// The output folder cannot be used: it is busy, or not a folder, or a file the run writes is in
/// the way. The message names the path and what to do (formation_demo exits 2).
class RunFolderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One run's hold on its output folder.
class RunFolder {
 public:
  /// Creates `out` if needed and locks it; then (and only then) empties DIR/partial/. Throws
  /// RunFolderError when another run holds the lock (touching nothing) or the folder is unusable.
  explicit RunFolder(std::filesystem::path out);
  /// Discards the staged outputs unless they were committed, and releases the lock.
  ~RunFolder();
  RunFolder(const RunFolder&) = delete;
  RunFolder& operator=(const RunFolder&) = delete;

  /// The folder the user sees.
  const std::filesystem::path& out() const noexcept { return out_; }
  /// Where the run writes everything: DIR/partial.
  const std::filesystem::path& staging() const noexcept { return staging_; }
  /// `staged`, a path under staging(), as it will be called once committed.
  std::filesystem::path shown(const std::filesystem::path& staged) const;

  /// Moves every staged file into DIR (each by rename, replacing the earlier run's), removes the
  /// earlier run's frames, plots and video that this run did not make, and removes DIR/partial.
  /// Returns one line per kind of earlier output removed ("200 frames in DIR/frames"). Throws
  /// std::runtime_error naming the file that could not be moved.
  std::vector<std::string> commit();
  /// Removes DIR/partial and everything in it; DIR keeps the earlier run's files.
  void discard() noexcept;
  /// Whether commit() ran.
  bool committed() const noexcept { return committed_; }

 private:
  std::filesystem::path out_, staging_;
  int lockFd_ = -1;
  bool committed_ = false, discarded_ = false;
};

/// Whether `name` is a frame file of the PNG writer ("frame_000123.png").
bool isFrameFile(const std::string& name);

}  // namespace formations::demo
