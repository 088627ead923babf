// formation_demo: runs a scenario file in a real Bullet world and writes telemetry.csv and
// summary.json. The library prints nothing; everything the user sees comes from here.
//
// Exit codes: 0 success, 1 runtime failure (I/O during the run, internal error), 2 bad usage or
// bad scenario or unusable output folder, 3 a vehicle–vehicle contact happened, 4 a follower
// control left its limits (a defect), 128 + signal when interrupted (130 SIGINT, 143 SIGTERM).
#include <formations/bullet/formation_action.h>
#include <formations/bullet/plan_checker.h>
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include "render_output.h"
#include "telemetry_output.h"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletDynamics/ConstraintSolver/btSequentialImpulseConstraintSolver.h>
#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#ifndef FORMATIONS_ASSETS_DIR
#error "FORMATIONS_ASSETS_DIR must be defined (demo/CMakeLists.txt sets it)"
#endif

namespace {

namespace fs = std::filesystem;
using formations::scenario::Scenario;
using formations::scenario::ScenarioError;

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
constexpr int kExitContact = 3;
constexpr int kExitLimitViolation = 4;
constexpr const char* kProgram = "formation_demo";
constexpr const char* kDefaultScenario = "scenarios/default.json";
constexpr double kProgressDelay = 1.0;     // s of wall time before the first progress line
constexpr double kProgressInterval = 0.2;  // s between progress lines
constexpr std::int64_t kMaxEventLines = 40;  // events printed one per line; the rest only counted

volatile std::sig_atomic_t gSignal = 0;
extern "C" void onSignal(int signo) { gSignal = signo; }

// ----------------------------------------------------------------------------- command line

/// What the command line asked for.
struct Options {
  std::optional<fs::path> scenario;  ///< none: the built-in default
  std::optional<fs::path> out;       ///< none: out/<scenario name>
  formations::demo::RenderSettings render;  ///< frames, plots, video (demo/render_output.h)
  formations::demo::TelemetrySettings telemetry;  ///< --telemetry-every, --telemetry-vehicles (demo/telemetry_output.h)
  std::optional<int> threads;        ///< --threads: overrides the scenario's "threads"
  std::string threadsError;          ///< a bad --threads value, reported after parsing
  bool help = false;
};

/// One flag. New modes (the renderer's --frames DIR, --width N, ...) are added as rows here.
struct Flag {
  const char* name;
  const char* value;  ///< name of the value in the help text, or nullptr for a switch
  const char* help;
  std::function<void(Options&, const std::string&)> apply;
};

const std::vector<Flag>& flags() {
  static const std::vector<Flag> table = [] {
    std::vector<Flag> t = {
      {"--out", "DIR", "write telemetry.csv, summary.json, frames/, plots/ and run.mp4 to DIR (default: out/<scenario name>)",
       [](Options& o, const std::string& v) { o.out = fs::path(v); }},
      {"--no-render", nullptr, "no frames and no video: telemetry and summary only (plots with --plots)",
       [](Options& o, const std::string&) { o.render.enabled = false; }},
      {"--threads", "N", "threads that advance the followers, 0 to 256 (0: one per core; default: the scenario's "
                         "\"threads\", else 0); telemetry and summary are identical for every N",
       [](Options& o, const std::string& v) {
         const bool digits = !v.empty() && v.size() <= 3 && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
         if (!digits || std::stoi(v) > 256) {
           if (o.threadsError.empty()) o.threadsError = "--threads: must be a whole number from 0 to 256, got '" + v + "'";
           return;
         }
         o.threads = std::stoi(v);
       }},
      {"--help", nullptr, "print this help and exit", [](Options& o, const std::string&) { o.help = true; }},
    };
    // The render flags (demo/render_output.h), before --help.
    for (const formations::demo::RenderFlag& f : formations::demo::renderFlags())
      t.insert(t.end() - 1, {f.name, f.value, f.help, [&f](Options& o, const std::string& v) { f.apply(o.render, v); }});
    // The telemetry flags (demo/telemetry_output.h), before --help.
    for (const formations::demo::TelemetryFlag& f : formations::demo::telemetryFlags())
      t.insert(t.end() - 1, {f.name, f.value, f.help, [&f](Options& o, const std::string& v) { f.apply(o.telemetry, v); }});
    return t;
  }();
  return table;
}

std::string usage() {
  std::string s = std::string("usage: ") + kProgram + " [SCENARIO.json]";
  for (const Flag& f : flags()) s += std::string(" [") + f.name + (f.value ? std::string(" ") + f.value : "") + "]";
  s += "\n\nRuns SCENARIO.json (default: the built-in " + std::string(kDefaultScenario) +
       " from the assets folder;\nFORMATIONS_ASSETS_DIR overrides where that is) in a Bullet world.\n\noptions:\n";
  for (const Flag& f : flags()) {
    std::string left = std::string("  ") + f.name + (f.value ? std::string(" ") + f.value : "");
    left.resize(std::max<std::size_t>(left.size() + 2, 18), ' ');
    s += left + f.help + "\n";
  }
  s += "\nexit codes: 0 ok, 1 runtime failure, 2 bad usage/scenario/output folder, 3 vehicle contact,\n"
       "            4 limit violation, 130/143 interrupted by SIGINT/SIGTERM\n";
  return s;
}

std::string validFlags() {
  std::string s;
  for (const Flag& f : flags()) s += (s.empty() ? "" : ", ") + std::string(f.name);
  return s;
}

/// Parses argv; on a usage error returns the message (the caller exits with code 2).
std::optional<std::string> parseArgs(int argc, char** argv, Options& o) {
  bool positionalOnly = false;
  for (int k = 1; k < argc; ++k) {
    const std::string arg = argv[k];
    if (positionalOnly || arg.empty() || arg[0] != '-' || arg == "-") {
      if (o.scenario) return "more than one scenario given ('" + o.scenario->string() + "' and '" + arg + "')";
      o.scenario = fs::path(arg);
      continue;
    }
    if (arg == "--") {
      positionalOnly = true;
      continue;
    }
    const std::size_t eq = arg.find('=');
    const std::string name = arg.substr(0, eq);
    const Flag* flag = nullptr;
    for (const Flag& f : flags())
      if (name == f.name) flag = &f;
    if (!flag) return "unknown option '" + name + "' (valid options: " + validFlags() + ")";
    std::string value;
    if (flag->value) {
      if (eq != std::string::npos) {
        value = arg.substr(eq + 1);
      } else if (k + 1 < argc) {
        value = argv[++k];
      } else {
        return "option " + name + " needs a value " + flag->value;
      }
      if (value.empty()) return "option " + name + " needs a non-empty value " + flag->value;
    } else if (eq != std::string::npos) {
      return "option " + name + " takes no value";
    }
    flag->apply(o, value);
  }
  if (!o.threadsError.empty()) return o.threadsError;
  return formations::demo::validate(o.render);
}

// ----------------------------------------------------------------------------- helpers

/// Testing aid (README, exit codes): FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION=STEP counts one
/// follower limit violation once the run has taken STEP steps, so that tests can reach exit code
/// 4 and its precedence without a defect. Unset: none. Sets `error` for a value that is no step.
// The clearance bound and the pair of slots that binds it, for the start-up line.
std::string clearanceText(const formations::Team& team) {
  const formations::TeamClearance& c = team.clearance();
  if (c.formation < 0) return "clearance: no two footprints meet within it";
  const std::string f = "formations." + team.formations()[static_cast<std::size_t>(c.formation)].name;
  const std::string a = c.a < 0 ? std::string("the leader") : f + "[" + std::to_string(c.a) + "]";
  char buf[160];
  std::snprintf(buf, sizeof buf, "clearance |K| <= %.6g 1/m (%s and %s[%d] meet at K = %.6g 1/m)", c.K, a.c_str(), f.c_str(),
                c.b, c.contactK);
  return buf;
}

std::optional<std::int64_t> forcedLimitViolation(std::string& error) {
  const char* v = std::getenv("FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION");
  if (!v) return std::nullopt;
  const std::string s = v;
  const bool digits = !s.empty() && s.size() <= 12 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits || std::stoll(s) < 1) {
    error = "FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION: must be a step number >= 1 (a testing aid), got '" + s + "'";
    return std::nullopt;
  }
  return std::stoll(s);
}

fs::path assetsDir() {
  const char* env = std::getenv("FORMATIONS_ASSETS_DIR");  // also where the renderer looks for meshes/
  return fs::path(env && *env ? env : FORMATIONS_ASSETS_DIR);
}

// A scenario name as a folder name: letters, digits and ._- kept, everything else '_'.
std::string folderName(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    s += ok ? c : '_';
  }
  if (s.empty() || s == "." || s == "..") s = "run";
  return s;
}

void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: nothing here blocks, and a second signal just sets the flag again
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

const char* signalName(int signo) { return signo == SIGINT ? "SIGINT" : signo == SIGTERM ? "SIGTERM" : "a signal"; }

/// Progress line on stderr: silent for the first second, then at most five updates a second.
class Progress {
 public:
  using Clock = std::chrono::steady_clock;
  Progress(std::int64_t total, Clock::time_point start) : total_(total), start_(start) {}
  void update(std::int64_t done) {
    const Clock::time_point now = Clock::now();
    const double elapsed = seconds(now - start_);
    if (elapsed < kProgressDelay || seconds(now - last_) < kProgressInterval) return;
    last_ = now;
    shown_ = onLine_ = true;
    // With frames, their count, rate and ETA replace the step rate (the line stays within 80 columns).
    const std::string frames = detail ? detail() : std::string();
    if (!frames.empty()) {
      std::fprintf(stderr, "\r%s: step %lld/%lld  %s   ", kProgram, static_cast<long long>(done),
                   static_cast<long long>(total_), frames.c_str());
    } else {
      std::fprintf(stderr, "\r%s: step %lld/%lld  %5.1f%%  %.0f steps/s   ", kProgram, static_cast<long long>(done),
                   static_cast<long long>(total_), 100.0 * static_cast<double>(done) / static_cast<double>(total_),
                   static_cast<double>(done) / elapsed);
    }
    std::fflush(stderr);
  }
  /// The frames' progress (render::formatProgress), or empty.
  std::function<std::string()> detail;
  /// Ends a progress line that is showing, so that other output starts on a line of its own.
  void interrupt() {
    if (!onLine_) return;
    std::fputc('\n', stderr);
    onLine_ = false;
  }
  void finish(std::int64_t done) {
    if (!shown_) return;
    last_ = {};
    update(done);
    interrupt();
  }
  static double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

 private:
  std::int64_t total_;
  Clock::time_point start_, last_{};
  bool shown_ = false, onLine_ = false;
};

/// Prints the team's new events (at most kMaxEventLines over the run) and forgets them.
std::int64_t printEvents(formations::Team& team, std::int64_t printedSoFar, Progress& progress) {
  std::int64_t printed = 0;
  for (const formations::Event& e : team.events()) {
    if (printedSoFar + printed >= kMaxEventLines) break;
    progress.interrupt();
    std::fprintf(stderr, "%s: event step %lld t %.6g s: %s%s (%.9g, %.9g)\n", kProgram, static_cast<long long>(e.step), e.t,
                 formations::toString(e.kind), e.follower >= 0 ? (" f" + std::to_string(e.follower)).c_str() : "",
                 e.value[0], e.value[1]);
    ++printed;
  }
  team.clearEvents();
  return printed;
}

// ----------------------------------------------------------------------------- the run

int run(const Options& options, std::optional<std::int64_t> forcedViolationStep) {
  const fs::path scenarioFile = options.scenario ? *options.scenario : assetsDir() / kDefaultScenario;
  Scenario sc;
  try {
    sc = formations::scenario::loadScenario(scenarioFile);
  } catch (const ScenarioError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return kExitUsage;
  }
  if (options.threads) sc.team.threads = *options.threads;
  if (const auto error = formations::demo::checkSelection(options.telemetry.vehicles, sc.team.followers.size())) {
    std::fprintf(stderr, "%s: %s\n", kProgram, error->c_str());
    return kExitUsage;
  }

  const fs::path out = options.out ? *options.out : fs::path("out") / folderName(sc.name);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) {
    std::fprintf(stderr, "%s: cannot create output folder %s: %s\n", kProgram, out.string().c_str(),
                 ec ? ec.message().c_str() : "exists and is not a folder");
    return kExitUsage;
  }
  const fs::path csvPath = out / "telemetry.csv", summaryPath = out / "summary.json";
  std::optional<formations::demo::Telemetry> telemetry;  // rows as --telemetry-every/--telemetry-vehicles ask
  try {
    telemetry.emplace(csvPath, options.telemetry, sc.steps());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: output folder %s is not writable: %s\n", kProgram, out.string().c_str(), e.what());
    return kExitUsage;
  }

  const std::int64_t steps = sc.steps();
  formations::scenario::SummaryBuilder summary;
  btDefaultCollisionConfiguration collisionConfig;
  btCollisionDispatcher dispatcher(&collisionConfig);
  btDbvtBroadphase broadphase;
  // Every vehicle moves every step: leaves stretched half a box along their motion leave the
  // tree a few times less often (a 10 000-vehicle world steps 1.8x faster; the contacts found
  // are the same, tests/benchmarks BM_WorldStep/formation_predict).
  broadphase.setVelocityPrediction(0.5);
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &collisionConfig);
  world.setGravity(btVector3(0.0, 0.0, -9.81));

  formations::bullet::ActionOptions actionOptions;
  actionOptions.virtualLeader = sc.virtualLeader;
  actionOptions.onMisuse = [](formations::bullet::Misuse kind, formations::bullet::VehicleId vehicle) {
    std::fprintf(stderr, "%s: misuse: %s (vehicle %d)\n", kProgram, formations::bullet::toString(kind), vehicle);
  };
  formations::bullet::FormationAction action(world, std::make_unique<formations::Team>(sc.team), actionOptions);
  const formations::Team& team = action.team();
  // Acquisition curves are checked against the other vehicles with Bullet before a follower
  // commits to one (scenario "collision_checking", default on).
  std::optional<formations::bullet::BulletPlanChecker> checker;
  if (sc.collisionChecking) {
    checker.emplace(team);
    action.team().setPlanChecker(&*checker);
  }
  std::size_t nextDisturbance = 0;
  const formations::control::SpeedInterval speeds = team.admissible().straightSpeeds();
  std::fprintf(stderr, "%s: %s: %zu followers, %lld steps of %.9g s; admissible leader |K| <= %.6g 1/m, u in [%.6g, %.6g] m/s\n",
               kProgram, sc.name.c_str(), team.followers().size(), static_cast<long long>(steps), sc.dt,
               team.admissible().curvatureBound(), speeds.lo, speeds.hi);
  std::fprintf(stderr, "%s: curvature bounds: limits |K| <= %.6g 1/m; %s\n", kProgram, team.clearance().limitK,
               clearanceText(team).c_str());

  world.addAction(&action);
  const auto start = Progress::Clock::now();
  Progress progress(steps, start);
  std::int64_t done = 0, printedEvents = 0;
  std::optional<formations::demo::RenderOutput> render;  // frames, plots and video (demo/render_output.h)
  try {
    render.emplace(options.render, out, sc, action, assetsDir());
    progress.detail = [&render] { return render->progressText(); };
    telemetry->write(team);
    summary.observe(team);
    render->observe();
    for (; done < steps && !gSignal; ++done) {
      // Scenario disturbances due by the middle of this step knock a follower out of place.
      while (nextDisturbance < sc.disturbances.size() &&
             sc.disturbances[nextDisturbance].t <= team.time() + 0.5 * sc.dt) {
        const auto& dist = sc.disturbances[nextDisturbance++];
        action.team().disturb(dist.follower, dist.dx, dist.dy, dist.dtheta);
      }
      // One fixed substep per call: Bullet's accumulator then holds exactly 0 after each call.
      world.stepSimulation(sc.dt, 1, sc.dt);
      if (team.stepCount() != done + 1) {
        std::fprintf(stderr, "%s: internal error: Bullet ran %lld team steps after %lld calls\n", kProgram,
                     static_cast<long long>(team.stepCount()), static_cast<long long>(done + 1));
        return kExitFailure;
      }
      telemetry->write(team);
      summary.observe(team);
      render->observe();
      printedEvents += printEvents(action.team(), printedEvents, progress);
      progress.update(done + 1);
    }
    progress.finish(done);
    world.removeAction(&action);
    telemetry->finish(team);  // an interrupted run's last step too
    const double wall = Progress::seconds(Progress::Clock::now() - start);
    summary.write(summaryPath, team, sc.name, action.contactSteps(), action.contactPairsTotal(), wall, gSignal != 0);

    std::fprintf(stderr, "%s: %lld steps (%.6g s simulated) in %.3g s wall\n", kProgram, static_cast<long long>(done),
                 team.time(), wall);
    render->finish(gSignal != 0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\n%s: %s\n", kProgram, e.what());
    return kExitFailure;
  }

  // A short account of the run; summary.json has the details.
  using formations::FollowerMode;
  std::fprintf(stderr, "%s: max err_pos %.3g m static, %.3g m switching, %.3g m acquiring; max |err_theta| %.3g rad static\n",
               kProgram, summary.maxErrPos(FollowerMode::kStatic), summary.maxErrPos(FollowerMode::kSwitching),
               summary.maxErrPos(FollowerMode::kAcquiring), summary.maxErrThetaStatic());
  std::fprintf(stderr, "%s: %s\n", kProgram, formations::demo::formationReport(summary.formationTime()).c_str());
  std::string events;
  std::int64_t totalEvents = 0;
  for (int k = 0; k < static_cast<int>(formations::EventKind::kCount); ++k) {
    const auto kind = static_cast<formations::EventKind>(k);
    const std::int64_t n = team.eventTotal(kind);
    if (n > 0) events += std::string(events.empty() ? "" : ", ") + formations::toString(kind) + " " + std::to_string(n);
    totalEvents += n;
  }
  if (totalEvents > printedEvents)
    std::fprintf(stderr, "%s: ... %lld more events not shown\n", kProgram, static_cast<long long>(totalEvents - printedEvents));
  std::fprintf(stderr, "%s: events: %s; leader clamped in %lld steps\n", kProgram, events.empty() ? "none" : events.c_str(),
               static_cast<long long>(team.clampedSteps()));

  int code = kExitOk;
  if (action.contactSteps() > 0) {
    std::fprintf(stderr, "%s: *** VEHICLE CONTACT: %lld substeps had touching vehicles (%lld pairs in total) ***\n", kProgram,
                 static_cast<long long>(action.contactSteps()), static_cast<long long>(action.contactPairsTotal()));
    code = kExitContact;
  }
  if (team.limitViolations() > 0) {
    std::fprintf(stderr, "%s: *** LIMIT VIOLATION: %lld follower control pieces left their limits (a defect) ***\n", kProgram,
                 static_cast<long long>(team.limitViolations()));
    code = kExitLimitViolation;
  }
  if (forcedViolationStep && done >= *forcedViolationStep) {
    std::fprintf(stderr, "%s: *** LIMIT VIOLATION forced at step %lld by FORMATIONS_DEBUG_FORCE_LIMIT_VIOLATION (a testing aid) ***\n",
                 kProgram, static_cast<long long>(*forcedViolationStep));
    code = kExitLimitViolation;
  }
  std::printf("%s: wrote %s (%lld rows) and %s\n", kProgram, csvPath.string().c_str(),
              static_cast<long long>(telemetry->rows()), summaryPath.string().c_str());
  render->printOutputs();
  if (code == kExitOk && !render->ok()) code = kExitFailure;  // gnuplot or ffmpeg ran and failed
  if (gSignal) {
    std::fprintf(stderr, "%s: interrupted by %s after %lld of %lld steps\n", kProgram, signalName(gSignal),
                 static_cast<long long>(done), static_cast<long long>(steps));
    return 128 + gSignal;
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // From the start, so that a Ctrl-C while loading still ends in complete files.
  installSignalHandlers();
  Options options;
  if (const auto error = parseArgs(argc, argv, options)) {
    std::fprintf(stderr, "%s: %s\n%s: try '%s --help'\n", kProgram, error->c_str(), kProgram, kProgram);
    return kExitUsage;
  }
  if (const auto error = formations::demo::validate(options.telemetry)) {
    std::fprintf(stderr, "%s: %s\n%s: try '%s --help'\n", kProgram, error->c_str(), kProgram, kProgram);
    return kExitUsage;
  }
  if (options.help) {
    std::fputs(usage().c_str(), stdout);
    return kExitOk;
  }
  std::string forcedError;
  const std::optional<std::int64_t> forced = forcedLimitViolation(forcedError);
  if (!forcedError.empty()) {
    std::fprintf(stderr, "%s: %s\n", kProgram, forcedError.c_str());
    return kExitUsage;
  }
  try {
    return run(options, forced);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return kExitFailure;
  }
}
