// formation_check: runs a scenario headless in a Bullet world, as formation_demo does (the same
// telemetry bytes), and checks what the user states about it: no vehicle contact, every follower
// in formation by a time, position error bounds, the telemetry of a golden file; a follower
// control outside its limits always fails. Each failure is one line naming the vehicle, the time
// and the value. CMake's formations_add_scenario_test (cmake/FormationsScenarioTest.cmake)
// registers a run of it as a ctest case.
#include "golden.h"
#include "output_budget.h"
#include "render_output.h"
#include "scenario_check.h"
#include "scenario_run.h"

#include <stdlib.h>

#include <algorithm>
#include <chrono>
#include <cmath>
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

constexpr const char* kProgram = "formation_check";

// ----------------------------------------------------------------------------- command line

struct Options {
  std::optional<fs::path> scenario;
  std::optional<fs::path> out;          // --out: keep the run's files here
  std::optional<fs::path> golden;       // --golden FILE
  std::optional<fs::path> writeGolden;  // --write-golden FILE
  std::optional<int> threads;
  std::uint64_t maxOutputBytes = fd::kDefaultMaxOutputBytes;  // --max-output-bytes
  fd::CheckSpec spec;
  fd::RenderSettings render;            // off unless --frames (or --plots)
  std::string error;                    // the first bad value, reported after parsing
  bool help = false;
};

using Flag = fd::CommandFlag<Options>;

void fail(Options& o, const std::optional<std::string>& message) {
  if (message && o.error.empty()) o.error = *message;
}

// A finite number >= lo (> lo when `open`); records an error naming the flag otherwise.
std::optional<double> parseNumber(Options& o, const char* flag, const std::string& v, double lo, bool open, const char* valid) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0' || !std::isfinite(x) || x < lo || (open && x == lo)) {
    fail(o, std::string(flag) + ": must be " + valid + ", got '" + v + "'");
    return std::nullopt;
  }
  return x;
}

const std::vector<Flag>& flags() {
  static const std::vector<Flag> table = [] {
    std::vector<Flag> t = {
        {"--no-contacts", nullptr, "fail if any two vehicle bodies overlap at any step (exit 3)",
         [](Options& o, const std::string&) { o.spec.noContacts = true; }},
        {"--formation-by", "S",
         "fail unless every follower is static in its slot from t <= S on (summary.json's formation_time; exit 5)",
         [](Options& o, const std::string& v) { o.spec.formationBy = parseNumber(o, "--formation-by", v, 0.0, false, "a time >= 0 s"); }},
        {"--max-static-error", "M", "fail if a follower's position error while static exceeds M metres (exit 6)",
         [](Options& o, const std::string& v) { o.spec.maxStaticError = parseNumber(o, "--max-static-error", v, 0.0, true, "a distance > 0 m"); }},
        {"--max-switch-error", "M", "fail if a follower's position error while switching exceeds M metres (exit 6)",
         [](Options& o, const std::string& v) { o.spec.maxSwitchError = parseNumber(o, "--max-switch-error", v, 0.0, true, "a distance > 0 m"); }},
        {"--golden", "FILE", "fail unless the telemetry has the hashes of golden FILE (exit 7)",
         [](Options& o, const std::string& v) { o.golden = fs::path(v); }},
        {"--write-golden", "FILE", "write the run's telemetry hashes to golden FILE (creating or replacing it)",
         [](Options& o, const std::string& v) { o.writeGolden = fs::path(v); }},
        {"--out", "DIR", "keep telemetry.csv, events.csv and summary.json (and frames, plots) in DIR "
                         "(default: a temporary folder, removed)",
         [](Options& o, const std::string& v) { o.out = fs::path(v); }},
        {"--frames", nullptr, "also render frames, plots and video into DIR as formation_demo does (needs --out)",
         [](Options& o, const std::string&) { o.render.enabled = true; }},
        {"--threads", "N", "threads that advance the followers, 0 to 256 (0: one per core); results do not change",
         [](Options& o, const std::string& v) { fail(o, fd::parseThreads(v, o.threads)); }},
        {"--max-output-bytes", "BYTES", "refuse a run estimated to write more than BYTES (suffix k, M, G, T: powers of "
                                        "1000; default 10G); the free space is checked as well (exit 2)",
         [](Options& o, const std::string& v) { fail(o, fd::parseMaxOutputBytes(v, o.maxOutputBytes)); }},
        {"--debug-limits-scale", "F",
         "TESTING AID: enforce every follower's limits shrunk by F (0 < F <= 1) about their middle, so that a valid "
         "scene breaches them (exit 4)",
         [](Options& o, const std::string& v) {
           const auto f = parseNumber(o, "--debug-limits-scale", v, 0.0, true, "a factor in (0, 1]");
           if (f && *f > 1.0) return fail(o, "--debug-limits-scale: must be a factor in (0, 1], got '" + v + "'");
           if (f) o.spec.limitsScale = *f;
         }},
        {"--help", nullptr, "print this help and exit", [](Options& o, const std::string&) { o.help = true; }},
    };
    // formation_demo's render flags (--width, --camera, --plots, ...), for --frames, before --help.
    for (const fd::RenderFlag& f : fd::renderFlags())
      t.insert(t.end() - 1, {f.name, f.value, f.help, [&f](Options& o, const std::string& v) { f.apply(o.render, v); }});
    return t;
  }();
  return table;
}

std::string usage() {
  std::string s = std::string("usage: ") + kProgram +
                  " SCENARIO.json [--no-contacts] [--formation-by S] [--max-static-error M] [--max-switch-error M]\n"
                  "       [--golden FILE | --write-golden FILE] [--out DIR [--frames]] [--threads N] [--max-output-bytes BYTES]\n"
                  "       [--debug-limits-scale F]\n\n"
                  "Runs SCENARIO.json headless in a Bullet world, exactly as formation_demo runs it (the same\n"
                  "telemetry bytes), and checks what the options state. A follower control outside its vehicle's\n"
                  "limits always fails; contacts are reported, and fail with --no-contacts. Each failure is one line\n"
                  "'FAIL <check>: <vehicle> at t = <s> s: <value and bound>'. One run at a time uses an output\n"
                  "folder; its files appear there only once the run has ended or was interrupted.\n\noptions:\n";
  s += fd::flagHelp(flags(), 24);
  s += "\nexit codes (with several failures, the first of 4, 3, 5, 6, 7 that applies):\n"
       "  0 every check holds          1 runtime failure            2 bad argument, scenario or golden file\n"
       "  3 vehicle contact            4 limit breach               5 formation time missed\n"
       "  6 position error bound       7 golden telemetry mismatch  130/143 interrupted (SIGINT/SIGTERM)\n";
  return s;
}

std::optional<std::string> parseArgs(int argc, char** argv, Options& o) {
  o.render.enabled = false;
  if (auto error = fd::parseCommandLine(argc, argv, flags(), o, o.scenario)) return error;
  if (!o.error.empty()) return o.error;
  if (o.help) return std::nullopt;
  if (!o.scenario) return std::string("no scenario given (formation_check SCENARIO.json [options])");
  if (o.golden && o.writeGolden) return std::string("--golden and --write-golden exclude each other (write first, then check)");
  if ((o.render.enabled || o.render.plots) && !o.out) return std::string("--frames and --plots need --out DIR for their files");
  if (!o.render.enabled && (o.render.video || o.render.framesOnly))
    return std::string("--video and --frames-only need --frames");
  return fd::validate(o.render);
}

// ----------------------------------------------------------------------------- helpers

std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// A fresh temporary folder, removed on destruction.
class ScratchDir {
 public:
  ScratchDir() {
    std::string pattern = (fs::temp_directory_path() / "formation_check.XXXXXX").string();
    if (::mkdtemp(pattern.data())) path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ec;
    if (!path_.empty()) fs::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// "f2, 1.2e-09 m at t = 3 s": the largest of one error kind over the followers.
std::string largest(const fd::RunObserver& run, bool statics) {
  double best = 0.0, t = 0.0;
  std::size_t who = 0;
  bool any = false;
  for (std::size_t i = 0; i < run.followers(); ++i) {
    const fd::Extreme& x = statics ? run.maxStaticError(i) : run.maxSwitchError(i);
    if (x.seen && (!any || !(x.value <= best))) {
      best = x.value;
      t = x.t;
      who = i;
      any = true;
    }
  }
  if (!any) return "none";
  return number(best) + " m (f" + std::to_string(who) + " at t = " + number(t) + " s)";
}

// ----------------------------------------------------------------------------- the run

int run(const Options& options) {
  int loadCode = fd::kExitBadInput;
  std::optional<Scenario> loaded = fd::loadScenarioForRun(kProgram, *options.scenario, loadCode);
  if (!loaded) return loadCode;
  Scenario& sc = *loaded;
  if (options.threads) sc.team.threads = *options.threads;
  std::optional<fd::TelemetryDigest> golden;
  if (options.golden) {
    try {
      golden = fd::readGolden(*options.golden);
    } catch (const fd::GoldenError& e) {
      std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
      return fd::kExitBadInput;
    }
  }

  // Within the output budget, one run per folder, everything staged in DIR/partial until the
  // run has ended (demo/scenario_run.h): a failed or concurrent check leaves DIR as it was.
  ScratchDir scratch;
  const fs::path out = options.out ? *options.out : scratch.path();
  if (out.empty()) {
    std::fprintf(stderr, "%s: cannot create a temporary output folder in %s\n", kProgram,
                 fs::temp_directory_path().string().c_str());
    return fd::kExitBadInput;
  }
  std::optional<fd::RunOutput> output;
  try {
    fd::BudgetAdvice advice;
    advice.overLimit = "fewer frames (--fps, --every, or no --frames), a shorter scene or a larger --max-output-bytes BYTES allow it";
    advice.overFreeSpace = options.out ? "choose another --out or write less (fewer frames, a shorter scene)"
                                       : "set TMPDIR to a larger file system, or give --out DIR elsewhere";
    output.emplace(out, *options.scenario, sc, fd::TelemetrySettings{}, options.render, options.maxOutputBytes, advice);
  } catch (const fd::RunOutputError& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return fd::kExitBadInput;
  }
  fd::Telemetry& telemetry = output->telemetry();

  // The world exactly as formation_demo builds it, so that the telemetry is the same bytes.
  const std::int64_t steps = sc.steps();
  formations::scenario::SummaryBuilder summary;
  fd::RunWorld world(sc, kProgram);
  formations::bullet::FormationAction& action = world.action();
  const formations::Team& team = world.team();
  std::fprintf(stderr, "%s: %s: %zu followers, %lld steps of %.9g s\n", kProgram, sc.name.c_str(), team.followers().size(),
               static_cast<long long>(steps), sc.dt);

  fd::RunObserver observer(team, options.spec);
  std::int64_t done = 0;
  bool interrupted = false;
  fd::TelemetryDigest digest;
  const auto start = std::chrono::steady_clock::now();
  std::optional<fd::RenderOutput> render;
  try {
    render.emplace(options.render, output->staging(), sc, action, fd::assetsDir(), [] { return fd::receivedSignal() != 0; });
    if (fd::receivedSignal()) return fd::interruptedBeforeRun(kProgram, "the fixed camera's pre-pass");
    telemetry.write(team);
    summary.observe(team);
    observer.observe(team, {}, team.time());
    render->observe();
    output->events().write(team);
    action.team().clearEvents();
    for (; done < steps && !fd::receivedSignal(); ++done) {
      // Bullet's collision pass of this substep sees the poses written by the previous one.
      const double posesAt = team.time();
      world.step();
      telemetry.write(team);
      summary.observe(team);
      observer.observe(team, action.contacts(), posesAt);
      render->observe();
      output->events().write(team);
      action.team().clearEvents();
    }
    if (done == 0 && fd::receivedSignal()) return fd::interruptedBeforeRun(kProgram, "the first step");
    // One more collision pass, over the final poses, which no step's pass saw.
    action.detectContactsNow();
    observer.observeContacts(action.contacts(), team.time());
    world.stop();
    telemetry.finish(team);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    render->finish(fd::receivedSignal() != 0);
    // The digest of the staged file, and the golden written from it, before the commit: a check
    // that cannot do either commits nothing.
    if (!fd::receivedSignal()) {
      digest = fd::digestTelemetry(output->staging() / "telemetry.csv", sc.name, steps);
      if (options.writeGolden) {
        // File names only: the golden is committed, the folders are the writer's.
        const std::string regenerate = std::string(kProgram) + " " + options.scenario->filename().string() +
                                       " --write-golden " + options.writeGolden->filename().string();
        fd::writeGolden(*options.writeGolden, digest, regenerate);
      }
    }
    interrupted = output->commit(kProgram, summary, action, sc.name, wall, *render);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    output->discard(kProgram);
    return fd::kExitRuntime;
  }
  if (interrupted) {
    std::fprintf(stderr, "%s: interrupted after %lld of %lld steps: nothing checked\n", kProgram,
                 static_cast<long long>(done), static_cast<long long>(steps));
    return 128 + fd::receivedSignal();
  }

  std::vector<fd::Failure> failures = observer.failures(options.spec);
  if (golden) {
    const std::vector<fd::Failure> g = fd::compareGolden(*golden, digest, *options.golden);
    failures.insert(failures.end(), g.begin(), g.end());
  }
  for (const fd::Failure& f : failures) std::printf("%s: %s\n", kProgram, fd::formatFailure(f).c_str());

  // What was measured, checked or not.
  const std::optional<double> formed = observer.formation().formationTime();
  std::printf("%s: %s: %lld steps; contacts: %s; limits: %s; %s; max err_pos static %s, switching %s; telemetry fnv1a64 %s\n",
              kProgram, sc.name.c_str(), static_cast<long long>(steps),
              observer.contactPairs() == 0 ? "none" : ("pairs touched " + std::to_string(observer.contactPairs())).c_str(),
              observer.limitBreachSteps() + observer.teamLimitViolations() == 0 ? "kept" : "BREACHED",
              formed ? ("in formation at t = " + number(*formed) + " s").c_str() : "not in formation at the end",
              largest(observer, true).c_str(), largest(observer, false).c_str(), fd::hex64(digest.file).c_str());
  if (options.writeGolden) std::printf("%s: wrote golden %s\n", kProgram, options.writeGolden->string().c_str());
  if (options.out) std::printf("%s: telemetry, events and summary in %s\n", kProgram, out.string().c_str());
  render->printOutputs(out);

  const fd::ExitCode code = fd::exitCodeOf(failures);
  if (code == fd::kExitPass) {
    std::string checked = "limits";
    if (options.spec.noContacts) checked += ", no contacts";
    if (options.spec.formationBy) checked += ", in formation by " + number(*options.spec.formationBy) + " s";
    if (options.spec.maxStaticError) checked += ", static error <= " + number(*options.spec.maxStaticError) + " m";
    if (options.spec.maxSwitchError) checked += ", switching error <= " + number(*options.spec.maxSwitchError) + " m";
    if (options.golden) checked += ", golden " + options.golden->string();
    std::printf("%s: PASS %s (%s)\n", kProgram, sc.name.c_str(), checked.c_str());
    return render->ok() ? fd::kExitPass : fd::kExitRuntime;
  }
  std::string counts;
  for (fd::CheckKind kind : {fd::CheckKind::kLimit, fd::CheckKind::kContact, fd::CheckKind::kFormation,
                             fd::CheckKind::kStaticError, fd::CheckKind::kSwitchError, fd::CheckKind::kGolden}) {
    const auto n = std::count_if(failures.begin(), failures.end(), [&](const fd::Failure& f) { return f.kind == kind; });
    if (n > 0) counts += (counts.empty() ? "" : ", ") + std::string(fd::toString(kind)) + " " + std::to_string(n);
  }
  const fd::CheckKind first = std::min_element(failures.begin(), failures.end(), [](const auto& a, const auto& b) {
                                return a.kind < b.kind;
                              })->kind;
  std::printf("%s: FAIL %s: exit %d (%s): %s\n", kProgram, sc.name.c_str(), static_cast<int>(code), fd::toString(first),
              counts.c_str());
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  fd::installSignalHandlers();
  Options options;
  if (const auto error = parseArgs(argc, argv, options)) return fd::usageError(kProgram, *error);
  if (options.help) {
    std::fputs(usage().c_str(), stdout);
    return fd::kExitPass;
  }
  try {
    return run(options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return fd::kExitRuntime;
  }
}
