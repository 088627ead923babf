#pragma once
/// @file Runs the real formation_demo binary and reads what it wrote (telemetry and events CSV,
/// summary).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "csv_fields.h"

extern char** environ;

namespace formations::testing {

namespace fs = std::filesystem;

/// The smallest scene the demo tests run: two cars (4 × 2 m, u in [2, 20] m/s, K_max 0.2 1/m) in
/// a vee 8 m behind a leader driving straight at 10 m/s, 6 m to each side, for `duration` s.
inline nlohmann::json twoCarsScenario(double duration) {
  nlohmann::json j = nlohmann::json::parse(R"({
    "name": "two cars",
    "dt": 0.016666666666666666,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [0, 0, 0], "controller": {"kind": "script", "segments": [[1, 10, 0]]}},
    "formations": {"vee": [[-8, 6], [-8, -6]]},
    "followers": [{"type": "car"}, {"type": "car"}],
    "schedule": [{"at": 0, "formation": "vee"}]
  })");
  j["duration"] = duration;
  return j;
}

/// How a demo run ended and what it printed.
struct DemoResult {
  int exitCode = -1;  ///< exit status, or −1 if it was killed by a signal
  int signal = 0;     ///< the signal that killed it, if any
  std::string out, err;
  double seconds = 0.0;  ///< wall time of the run
};

inline std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void writeFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

/// A fresh folder for one test, removed when the test passes (kept for inspection otherwise).
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    // Parameterised tests have '/' in their names.
    std::string name = "formations_" + std::string(info->test_suite_name()) + "_" + info->name() + "_" + std::to_string(::getpid());
    for (char& c : name)
      if (c == '/') c = '_';
    path_ = fs::temp_directory_path() / name;
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

/// A started demo process; stdout and stderr go to files in `dir`.
class DemoProcess {
 public:
  /// Starts formation_demo with `args` in working directory `cwd`; `env` entries ("K=V") are
  /// added to the environment.
  DemoProcess(const std::vector<std::string>& args, const fs::path& dir, const fs::path& cwd,
              const std::vector<std::string>& env = {})
      : outFile_(dir / "demo.stdout"), errFile_(dir / "demo.stderr"), start_(std::chrono::steady_clock::now()) {
    std::vector<std::string> argvStore{FORMATIONS_DEMO_EXE};
    argvStore.insert(argvStore.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argvStore) argv.push_back(a.data());
    argv.push_back(nullptr);

    // The inherited environment minus FORMATIONS_ASSETS_DIR (a test sets it only on purpose) and
    // minus anything `env` sets.
    auto keyOf = [](const std::string& kv) { return kv.substr(0, kv.find('=')); };
    std::vector<std::string> envStore;
    for (char** e = environ; *e; ++e) {
      const std::string kv = *e, key = keyOf(kv);
      bool overridden = key == "FORMATIONS_ASSETS_DIR";
      for (const std::string& x : env) overridden |= keyOf(x) == key;
      if (!overridden) envStore.push_back(kv);
    }
    envStore.insert(envStore.end(), env.begin(), env.end());
    std::vector<char*> envp;
    for (auto& e : envStore) envp.push_back(e.data());
    envp.push_back(nullptr);

    // Change directory in the child only: spawn through /bin/sh -c 'cd DIR && exec "$@"'.
    std::vector<std::string> shStore{"/bin/sh", "-c", "cd \"$0\" && exec \"$@\"", cwd.string()};
    for (auto& a : argvStore) shStore.push_back(a);
    std::vector<char*> shArgv;
    for (auto& a : shStore) shArgv.push_back(a.data());
    shArgv.push_back(nullptr);

    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, outFile_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, 2, errFile_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int rc = posix_spawn(&pid_, "/bin/sh", &actions, nullptr, shArgv.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
      ADD_FAILURE() << "posix_spawn failed: " << rc;
      pid_ = -1;
    }
  }
  ~DemoProcess() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  DemoProcess(const DemoProcess&) = delete;
  DemoProcess& operator=(const DemoProcess&) = delete;

  pid_t pid() const { return pid_; }
  void sendSignal(int signo) const {
    if (pid_ > 0) ::kill(pid_, signo);
  }
  /// Waits for the process to end.
  DemoResult wait() {
    DemoResult r;
    if (pid_ <= 0) return r;
    int status = 0;
    while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    waited_ = true;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (WIFEXITED(status)) r.exitCode = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) r.signal = WTERMSIG(status);
    r.out = readFile(outFile_);
    r.err = readFile(errFile_);
    return r;
  }

 private:
  fs::path outFile_, errFile_;
  std::chrono::steady_clock::time_point start_;
  pid_t pid_ = -1;
  bool waited_ = false;
};

/// Runs formation_demo to completion.
inline DemoResult runDemo(const std::vector<std::string>& args, const fs::path& dir, std::optional<fs::path> cwd = std::nullopt,
                          const std::vector<std::string>& env = {}) {
  DemoProcess p(args, dir, cwd ? *cwd : dir, env);
  return p.wait();
}

/// One parsed telemetry row.
struct Row {
  long long step = 0;
  double t = 0;
  std::string id, role, mode;
  double x = 0, y = 0, theta = 0, u = 0, K = 0, d = 0, p = 0, q = 0, errPos = 0, errTheta = 0;
};

/// Reads the lines of `in` after its header (line 1): each must have `count` comma-separated
/// fields, else the test fails and reading stops. Calls row(fields, num, lineNo, line), where
/// num(k) is field k as a number (the test fails where it is not one).
template <class RowFn>
void forEachCsvRow(std::istream& in, const fs::path& file, std::size_t count, RowFn&& row) {
  std::string line;
  std::size_t lineNo = 1;
  while (std::getline(in, line)) {
    ++lineNo;
    const std::vector<std::string> f = csvFields(line);
    if (f.size() != count) {
      ADD_FAILURE() << file << ":" << lineNo << ": " << f.size() << " fields: " << line;
      return;
    }
    auto num = [&](int k) {
      char* end = nullptr;
      const double v = std::strtod(f[k].c_str(), &end);
      if (f[k].empty() || *end != '\0') ADD_FAILURE() << file << ":" << lineNo << ": field " << k << " is not a number: " << f[k];
      return v;
    };
    row(f, num, lineNo, line);
  }
}

/// Reads telemetry.csv: checks the header and that every line has 15 well-formed fields.
inline std::vector<Row> readTelemetry(const fs::path& file, std::string* header = nullptr) {
  std::vector<Row> rows;
  std::ifstream in(file);
  std::string line;
  if (!std::getline(in, line)) {
    ADD_FAILURE() << "empty telemetry " << file;
    return rows;
  }
  if (header) *header = line;
  forEachCsvRow(in, file, 15, [&](const std::vector<std::string>& f, auto num, std::size_t, const std::string&) {
    Row r;
    r.step = static_cast<long long>(num(0));
    r.t = num(1);
    r.id = f[2];
    r.role = f[3];
    r.mode = f[4];
    r.x = num(5);
    r.y = num(6);
    r.theta = num(7);
    r.u = num(8);
    r.K = num(9);
    r.d = num(10);
    r.p = num(11);
    r.q = num(12);
    r.errPos = num(13);
    r.errTheta = num(14);
    rows.push_back(std::move(r));
  });
  return rows;
}

/// One parsed events.csv row; the number fields also as written (to compare text with text).
struct EventRow {
  long long step = 0;
  double t = 0, d = 0, a = 0, b = 0;
  std::string kind, vehicle;
  std::string tText, dText;
};

/// The exact events.csv header.
inline constexpr const char* kEventsHeader = "step,t,d,kind,vehicle,a,b";

/// Reads events.csv: checks the header and that every line has 7 fields, numbers where numbers
/// belong and a complete last line.
inline std::vector<EventRow> readEvents(const fs::path& file) {
  std::vector<EventRow> rows;
  const std::string text = readFile(file);
  if (text.empty() || text.back() != '\n') {
    ADD_FAILURE() << file << ": empty, or the last line is not complete";
    return rows;
  }
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  if (line != kEventsHeader) ADD_FAILURE() << file << ": header " << line;
  forEachCsvRow(in, file, 7, [&](const std::vector<std::string>& f, auto num, std::size_t lineNo, const std::string& line) {
    EventRow r;
    r.step = static_cast<long long>(num(0));
    if (std::to_string(r.step) != f[0]) ADD_FAILURE() << file << ":" << lineNo << ": step is not a whole number: " << f[0];
    r.t = num(1);
    r.d = num(2);
    r.kind = f[3];
    r.vehicle = f[4];
    r.a = num(5);
    r.b = num(6);
    r.tText = f[1];
    r.dText = f[2];
    if (r.kind.empty() || r.vehicle.empty()) ADD_FAILURE() << file << ":" << lineNo << ": empty kind or vehicle: " << line;
    rows.push_back(std::move(r));
  });
  return rows;
}

}  // namespace formations::testing
