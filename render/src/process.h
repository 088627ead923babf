#pragma once
// Running an external program with its output captured in a log file.
#include <string>
#include <vector>

namespace formations::render::detail {

/// Runs `program` (a full path) with `args`, stdin from /dev/null, stdout and stderr appended to
/// `logPath`, and waits. Returns the exit status, or -1 (with `error` set) if it could not run
/// or was killed by a signal.
int runProcess(const std::string& program, const std::vector<std::string>& args, const std::string& logPath,
               std::string& error);

}  // namespace formations::render::detail
