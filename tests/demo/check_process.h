#pragma once
/// @file Runs formation_demo or formation_check to completion and reads its scenes and outputs
/// (for the formation-time and checker tests).
#include "demo_process.h"

#include <cstdlib>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <sys/wait.h>

namespace formations::testing {

/// How a program run ended and what it printed.
struct ProgramResult {
  int exitCode = -1;  ///< exit status, −1 when it did not exit normally
  std::string out, err;
};

/// Runs `exe` with `args` in folder `dir` (stdout and stderr to files there), to completion.
inline ProgramResult runProgram(const std::string& exe, const std::vector<std::string>& args, const fs::path& dir) {
  auto quote = [](const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  std::string cmd = "cd " + quote(dir.string()) + " && exec " + quote(exe);
  for (const std::string& a : args) cmd += " " + quote(a);
  cmd += " >" + quote((dir / "run.stdout").string()) + " 2>" + quote((dir / "run.stderr").string());
  const int status = std::system(cmd.c_str());
  ProgramResult r;
  if (status != -1 && WIFEXITED(status)) r.exitCode = WEXITSTATUS(status);
  r.out = readFile(dir / "run.stdout");
  r.err = readFile(dir / "run.stderr");
  return r;
}

/// The consumer test scenes (tests/cmake_export/scenarios), by file name.
inline fs::path scene(const std::string& name) {
  return fs::path(FORMATIONS_SOURCE_DIR) / "tests" / "cmake_export" / "scenarios" / name;
}

/// Per follower id ("f0", ...): its telemetry rows in step order.
inline std::map<std::string, std::vector<Row>> followerRows(const std::vector<Row>& rows) {
  std::map<std::string, std::vector<Row>> by;
  for (const Row& r : rows)
    if (r.role == "follower") by[r.id].push_back(r);
  return by;
}

/// From telemetry alone: the t of the last row of `rows` whose mode is not static, or the first
/// row's t if there is none; std::nullopt when the last row is not static.
inline std::optional<double> lastNotStatic(const std::vector<Row>& rows) {
  if (rows.empty()) return std::nullopt;
  if (rows.back().mode != "static") return std::nullopt;
  double t = rows.front().t;
  for (const Row& r : rows)
    if (r.mode != "static") t = r.t;
  return t;
}

/// "%.6g", as formation_check prints times and values.
inline std::string g6(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace formations::testing
