// formation_demo: runs a scenario file in a real Bullet world and writes telemetry.csv,
// events.csv and summary.json. The library prints nothing; everything the user sees comes from here.
//
// Exit codes: 0 success, 1 runtime failure (I/O during the run, internal error), 2 bad usage or
// bad scenario or unusable output folder (also one in use by another run), 3 a vehicle–vehicle contact happened, 4 a follower
// control left its limits (a defect), 128 + signal when interrupted (130 SIGINT, 143 SIGTERM).
#include "output_budget.h"
#include "render_output.h"
#include "scenario_run.h"
#include "telemetry_output.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

namespace {

namespace fs = std::filesystem;
namespace fd = formations::demo;
using formations::scenario::Scenario;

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

// ----------------------------------------------------------------------------- command line

/// What the command line asked for.
struct Options {
  std::optional<fs::path> scenario;  ///< none: the built-in default
  std::optional<fs::path> out;       ///< none: out/<scenario name>
  fd::RenderSettings render;  ///< frames, plots, video (demo/render_output.h)
  fd::TelemetrySettings telemetry;  ///< --telemetry-every, --telemetry-vehicles (demo/telemetry_output.h)
  std::optional<int> threads;        ///< --threads: overrides the scenario's "threads"
  formations::bullet::Residency residency = formations::bullet::Residency::kAll;  ///< --residency
  std::uint64_t maxOutputBytes = fd::kDefaultMaxOutputBytes;  ///< --max-output-bytes
  std::string error;                 ///< the first bad value, reported after parsing
  bool help = false;
};

void fail(Options& o, const std::optional<std::string>& message) {
  if (message && o.error.empty()) o.error = *message;
}

/// One flag. New modes (the renderer's --frames DIR, --width N, ...) are added as rows here.
using Flag = fd::CommandFlag<Options>;

const std::vector<Flag>& flags() {
  static const std::vector<Flag> table = [] {
    std::vector<Flag> t = {
      {"--out", "DIR", "write telemetry.csv, events.csv, summary.json, frames/, plots/ and run.mp4 to DIR (default: "
               "out/<scenario name>)",
       [](Options& o, const std::string& v) { o.out = fs::path(v); }},
      {"--no-render", nullptr, "no frames and no video: telemetry, events and summary only (plots with --plots)",
       [](Options& o, const std::string&) { o.render.enabled = false; }},
      {"--threads", "N", "threads that advance the followers, 0 to 256 (0: one per core; default: the scenario's "
                         "\"threads\", else 0); telemetry, events and summary are identical for every N",
       [](Options& o, const std::string& v) { fail(o, fd::parseThreads(v, o.threads)); }},
      {"--residency", "all|near", "which vehicles are bodies in the Bullet world: all (default) or near (only those "
                                  "near another vehicle or a dynamic body; for big teams); the output does not change",
       [](Options& o, const std::string& v) { fail(o, fd::parseResidency(v, o.residency)); }},
      {"--max-output-bytes", "BYTES", "refuse a run estimated to write more than BYTES (suffix k, M, G, T: powers of "
                                      "1000; default 10G); the free space is checked as well",
       [](Options& o, const std::string& v) { fail(o, fd::parseMaxOutputBytes(v, o.maxOutputBytes)); }},
      {"--help", nullptr, "print this help and exit", [](Options& o, const std::string&) { o.help = true; }},
    };
    // The render flags (demo/render_output.h), before --help.
    for (const fd::RenderFlag& f : fd::renderFlags())
      t.insert(t.end() - 1, {f.name, f.value, f.help, [&f](Options& o, const std::string& v) { f.apply(o.render, v); }});
    // The telemetry flags (demo/telemetry_output.h), before --help.
    for (const fd::TelemetryFlag& f : fd::telemetryFlags())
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
  s += fd::flagHelp(flags(), 18);
  s += "\nexit codes: 0 ok, 1 runtime failure, 2 bad usage/scenario/output folder, 3 vehicle contact,\n"
       "            4 limit violation, 130/143 interrupted by SIGINT/SIGTERM\n";
  return s;
}

/// Parses argv; on a usage error returns the message (the caller exits with code 2).
std::optional<std::string> parseArgs(int argc, char** argv, Options& o) {
  if (auto error = fd::parseCommandLine(argc, argv, flags(), o, o.scenario)) return error;
  if (!o.error.empty()) return o.error;
  return fd::validate(o.render);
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

/// Writes the team's new events to events.csv, prints them (at most kMaxEventLines over the run)
/// and forgets them.
std::int64_t drainEvents(formations::Team& team, formations::scenario::EventWriter& events, std::int64_t printedSoFar,
                         Progress& progress) {
  events.write(team);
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
  const fs::path scenarioFile = options.scenario ? *options.scenario : fd::assetsDir() / kDefaultScenario;
  int loadCode = fd::kRunExitBadInput;
  std::optional<Scenario> loaded = fd::loadScenarioForRun(kProgram, scenarioFile, loadCode);
  if (!loaded) return loadCode;
  Scenario& sc = *loaded;
  // The renderer draws a type with one of its built-in meshes, chosen by the mesh file's name;
  // a file that is not there is most likely a typo.
  const fs::path assets = fd::assetsDir();
  for (const formations::VehicleType& type : sc.team.vehicleTypes) {
    std::error_code ec;
    if (type.mesh.empty() || fs::exists(assets / "meshes" / type.mesh, ec) || fs::exists(assets / type.mesh, ec))
      continue;
    std::fprintf(stderr, "%s: warning: %s: vehicle_types.%s.mesh: no file \"%s\" in %s; vehicles of this type are drawn with the built-in %s mesh\n",
                 kProgram, scenarioFile.string().c_str(), type.name.c_str(), type.mesh.c_str(), (assets / "meshes").string().c_str(),
                 fd::vehicleKind(type) == formations::render::VehicleKind::kAircraft ? "aircraft" : "car");
  }
  if (options.threads) sc.team.threads = *options.threads;
  if (const auto error = fd::checkSelection(options.telemetry.vehicles, sc.team.followers.size())) {
    std::fprintf(stderr, "%s: %s\n", kProgram, error->c_str());
    return kExitUsage;
  }

  // Within the output budget, one run per folder, everything staged in DIR/partial until the
  // run has complete files (demo/scenario_run.h).
  const fs::path out = options.out ? *options.out : fs::path("out") / folderName(sc.name);
  std::optional<fd::RunOutput> output;
  try {
    output.emplace(out, scenarioFile, sc, options.telemetry, options.render, options.maxOutputBytes);
  } catch (const fd::RunOutputError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return kExitUsage;
  }
  fd::Telemetry& telemetry = output->telemetry();  // rows as --telemetry-every/--telemetry-vehicles ask
  formations::scenario::EventWriter& eventsCsv = output->events();  // every event, whatever those flags say

  const std::int64_t steps = sc.steps();
  formations::scenario::SummaryBuilder summary;
  fd::RunWorld world(sc, kProgram, options.residency);
  formations::bullet::FormationAction& action = world.action();
  const formations::Team& team = world.team();
  const formations::control::SpeedInterval speeds = team.admissible().straightSpeeds();
  std::fprintf(stderr, "%s: %s: %zu followers, %lld steps of %.9g s; admissible leader |K| <= %.6g 1/m, u in [%.6g, %.6g] m/s\n",
               kProgram, sc.name.c_str(), team.followers().size(), static_cast<long long>(steps), sc.dt,
               team.admissible().curvatureBound(), speeds.lo, speeds.hi);
  std::fprintf(stderr, "%s: curvature bounds: limits |K| <= %.6g 1/m; %s\n", kProgram, team.clearance().limitK,
               clearanceText(team).c_str());

  const auto start = Progress::Clock::now();
  Progress progress(steps, start);
  std::int64_t done = 0, printedEvents = 0;
  std::optional<fd::RenderOutput> render;  // frames, plots and video (demo/render_output.h)
  try {
    render.emplace(options.render, output->staging(), sc, action, assets, [] { return fd::receivedSignal() != 0; });
    if (fd::receivedSignal()) return fd::interruptedBeforeRun(kProgram, "the fixed camera's pre-pass");
    progress.detail = [&render] { return render->progressText(); };
    telemetry.write(team);
    summary.observe(team);
    render->observe();
    printedEvents += drainEvents(action.team(), eventsCsv, printedEvents, progress);
    for (; done < steps && !fd::receivedSignal(); ++done) {
      world.step();
      telemetry.write(team);
      summary.observe(team);
      render->observe();
      printedEvents += drainEvents(action.team(), eventsCsv, printedEvents, progress);
      progress.update(done + 1);
    }
    progress.finish(done);
    if (done == 0 && fd::receivedSignal()) return fd::interruptedBeforeRun(kProgram, "the first step");
    world.stop();
    telemetry.finish(team);  // an interrupted run's last step too
    const double wall = Progress::seconds(Progress::Clock::now() - start);
    std::fprintf(stderr, "%s: %lld steps (%.6g s simulated) in %.3g s wall\n", kProgram, static_cast<long long>(done),
                 team.time(), wall);
    render->finish(fd::receivedSignal() != 0);
    output->commit(kProgram, summary, action, sc.name, wall, *render);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\n%s: %s\n", kProgram, e.what());
    output->discard(kProgram);
    return kExitFailure;
  }

  // A short account of the run; summary.json has the details.
  using formations::FollowerMode;
  std::fprintf(stderr, "%s: max err_pos %.3g m static, %.3g m switching, %.3g m acquiring; max |err_theta| %.3g rad static\n",
               kProgram, summary.maxErrPos(FollowerMode::kStatic), summary.maxErrPos(FollowerMode::kSwitching),
               summary.maxErrPos(FollowerMode::kAcquiring), summary.maxErrThetaStatic());
  std::fprintf(stderr, "%s: %s\n", kProgram, fd::formationReport(summary.formationTime()).c_str());
  std::string events;
  std::int64_t totalEvents = 0;
  for (int k = 0; k < static_cast<int>(formations::EventKind::kCount); ++k) {
    const auto kind = static_cast<formations::EventKind>(k);
    const std::int64_t n = team.eventTotal(kind);
    if (n > 0) events += std::string(events.empty() ? "" : ", ") + formations::toString(kind) + " " + std::to_string(n);
    totalEvents += n;
  }
  if (totalEvents > printedEvents)
    std::fprintf(stderr, "%s: ... %lld more events not shown (in events.csv)\n", kProgram,
                 static_cast<long long>(totalEvents - printedEvents));
  if (eventsCsv.dropped() > 0)
    std::fprintf(stderr, "%s: %lld events did not fit in the team's event store and are not in events.csv "
                 "(summary.json: events_dropped)\n", kProgram, static_cast<long long>(eventsCsv.dropped()));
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
  std::printf("%s: wrote %s (%lld rows), %s (%lld events) and %s\n", kProgram, output->csvPath().string().c_str(),
              static_cast<long long>(telemetry.rows()), output->eventsPath().string().c_str(),
              static_cast<long long>(eventsCsv.rows()), output->summaryPath().string().c_str());
  render->printOutputs(out);
  if (code == kExitOk && !render->ok()) code = kExitFailure;  // gnuplot or ffmpeg ran and failed
  if (const int signo = fd::receivedSignal()) {
    std::fprintf(stderr, "%s: interrupted by %s after %lld of %lld steps\n", kProgram, fd::signalName(signo),
                 static_cast<long long>(done), static_cast<long long>(steps));
    return 128 + signo;
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  // From the start, so that a Ctrl-C while loading still ends in complete files.
  fd::installSignalHandlers();
  Options options;
  if (const auto error = parseArgs(argc, argv, options)) return fd::usageError(kProgram, *error);
  if (const auto error = fd::validate(options.telemetry)) return fd::usageError(kProgram, *error);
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
