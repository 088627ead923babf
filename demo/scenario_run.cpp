#include "scenario_run.h"

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <system_error>

#ifndef FORMATIONS_ASSETS_DIR
#error "FORMATIONS_ASSETS_DIR must be defined (demo/CMakeLists.txt sets it)"
#endif

namespace formations::demo {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t gSignal = 0;
extern "C" void onSignal(int signo) { gSignal = signo; }

bool isWholeNumber(const std::string& v, std::size_t maxDigits) {
  return !v.empty() && v.size() <= maxDigits && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Throws RunOutputError unless the run fits the budget; the folder is not touched.
const fs::path& checkedAgainstBudget(const fs::path& out, const fs::path& scenarioFile, const scenario::Scenario& sc,
                                     const TelemetrySettings& t, const RenderSettings& r, std::uint64_t maxBytes,
                                     const BudgetAdvice& advice) {
  const auto vehicles = static_cast<std::int64_t>(t.vehicles.all ? 1 + sc.team.followers.size()
                                                                 : (t.vehicles.leader ? 1 : 0) + t.vehicles.followers.size());
  std::int64_t frames = 0;
  if (r.enabled)
    frames = std::max<std::int64_t>(1, r.every > 0 ? (sc.steps() + r.every - 1) / r.every
                                                   : static_cast<std::int64_t>(std::ceil(static_cast<double>(sc.steps()) * sc.dt * r.fps - 1e-6)));
  const OutputEstimate estimate = estimateOutput(sc.steps(), vehicles, t.every, frames, r.width, r.height);
  if (const auto error = checkBudget(estimate, maxBytes, out, advice)) throw RunOutputError(scenarioFile.string() + ": " + *error);
  return out;
}

}  // namespace

// ----------------------------------------------------------------------------- command line

int usageError(const char* program, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n%s: try '%s --help'\n", program, message.c_str(), program, program);
  return kRunExitBadInput;
}

std::optional<std::string> parseThreads(const std::string& value, std::optional<int>& threads) {
  if (!isWholeNumber(value, 3) || std::stoi(value) > 256)
    return "--threads: must be a whole number from 0 to 256, got '" + value + "'";
  threads = std::stoi(value);
  return std::nullopt;
}

std::optional<std::string> parseResidency(const std::string& value, bullet::Residency& residency) {
  if (value == "all") {
    residency = bullet::Residency::kAll;
  } else if (value == "near") {
    residency = bullet::Residency::kNear;
  } else {
    return "--residency: must be all (every vehicle a body in the world) or near (only vehicles near another "
           "vehicle or a non-static body), got '" + value + "'";
  }
  return std::nullopt;
}

std::optional<std::string> parseMaxOutputBytes(const std::string& value, std::uint64_t& bytes) {
  const auto n = parseByteCount(value);
  if (!n) return "--max-output-bytes: must be a whole number of bytes, optionally with k, M, G or T, got '" + value + "'";
  bytes = *n;
  return std::nullopt;
}

// ----------------------------------------------------------------------------- signals

void installSignalHandlers() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: nothing here blocks, and a second signal just sets the flag again
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int receivedSignal() noexcept { return gSignal; }

const char* signalName(int signo) noexcept {
  return signo == SIGINT ? "SIGINT" : signo == SIGTERM ? "SIGTERM" : "a signal";
}

void blockSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigprocmask(SIG_BLOCK, &set, nullptr);
}

int interruptedBeforeRun(const char* program, const char* during) {
  std::fprintf(stderr, "\n%s: interrupted by %s during %s; nothing written\n", program, signalName(gSignal), during);
  return 128 + gSignal;
}

// ----------------------------------------------------------------------------- loading

fs::path assetsDir() {
  const char* env = std::getenv("FORMATIONS_ASSETS_DIR");  // also where the renderer looks for meshes/
  return fs::path(env && *env ? env : FORMATIONS_ASSETS_DIR);
}

std::optional<scenario::Scenario> loadScenarioForRun(const char* program, const fs::path& file, int& exitCode) {
  std::optional<scenario::Scenario> sc;
  try {
    sc = scenario::loadScenario(file);
  } catch (const scenario::ScenarioError& e) {
    // A signal while reading is an interrupt, however the read ended.
    if (gSignal) {
      exitCode = interruptedBeforeRun(program, "loading the scenario");
      return std::nullopt;
    }
    std::fprintf(stderr, "%s: %s\n", program, e.what());
    exitCode = kRunExitBadInput;
    return std::nullopt;
  }
  if (gSignal) {
    exitCode = interruptedBeforeRun(program, "loading the scenario");
    return std::nullopt;
  }
  return sc;
}

// ----------------------------------------------------------------------------- the world

namespace {
bullet::ActionOptions actionOptions(const scenario::Scenario& sc, const char* program, bullet::Residency residency) {
  bullet::ActionOptions o;
  o.residency = residency;
  o.virtualLeader = sc.virtualLeader;
  o.fixedTimeStep = sc.dt;  // the team steps by sc.dt itself with single-precision Bullet too
  o.onMisuse = [program](bullet::Misuse kind, bullet::VehicleId vehicle) {
    std::fprintf(stderr, "%s: misuse: %s (vehicle %d)\n", program, bullet::toString(kind), vehicle);
  };
  return o;
}
}  // namespace

RunWorld::RunWorld(const scenario::Scenario& sc, const char* program, bullet::Residency residency)
    : sc_(sc),
      dispatcher_(&collisionConfig_),
      world_(&dispatcher_, &broadphase_, &solver_, &collisionConfig_),
      action_(world_, std::make_unique<Team>(sc.team), actionOptions(sc, program, residency)) {
  // Acquisition curves are checked against the other vehicles with Bullet before a follower
  // commits to one (scenario "collision_checking", default on).
  if (sc.collisionChecking) {
    checker_.emplace(action_.team(), 0.0, sc.collisionInflation);
    action_.team().setPlanChecker(&*checker_);
  }
  world_.addAction(&action_);
  added_ = true;
}

RunWorld::~RunWorld() { stop(); }

void RunWorld::stop() noexcept {
  if (added_) world_.removeAction(&action_);
  added_ = false;
}

void RunWorld::step() {
  const Team& team = action_.team();
  // Scenario disturbances due by the middle of this step knock a follower out of place.
  while (nextDisturbance_ < sc_.disturbances.size() && sc_.disturbances[nextDisturbance_].t <= team.time() + 0.5 * sc_.dt) {
    const auto& d = sc_.disturbances[nextDisturbance_++];
    action_.team().disturb(d.follower, d.dx, d.dy, d.dtheta);
  }
  // One fixed substep per call: Bullet's accumulator then holds exactly 0 after each call.
  world_.stepSimulation(sc_.dt, 1, sc_.dt);
  ++steps_;
  if (team.stepCount() != steps_)
    throw std::runtime_error("internal error: Bullet ran " + std::to_string(team.stepCount()) + " team steps after " +
                             std::to_string(steps_) + " calls");
}

// ----------------------------------------------------------------------------- the output

RunOutput::RunOutput(const fs::path& out, const fs::path& scenarioFile, const scenario::Scenario& sc,
                     const TelemetrySettings& telemetry, const RenderSettings& render, std::uint64_t maxBytes,
                     const BudgetAdvice& advice)
    : folder_(checkedAgainstBudget(out, scenarioFile, sc, telemetry, render, maxBytes, advice)) {
  try {
    telemetry_.emplace(folder_.staging() / "telemetry.csv", telemetry, sc.steps());
    events_.emplace(folder_.staging() / "events.csv");
  } catch (const std::exception& e) {
    throw RunOutputError("output folder " + out.string() + " is not writable: " + e.what());
  }
}

bool RunOutput::commit(const char* program, scenario::SummaryBuilder& summary, const bullet::FormationAction& action,
                       const std::string& scenarioName, double wallSeconds, const RenderOutput& render) {
  // From here on a signal stays pending (and is dropped at exit): summary.json's "interrupted"
  // and the exit code both read the signal once, now.
  blockSignals();
  const bool interrupted = gSignal != 0;
  const fs::path stagedVideo = staging() / "run.mp4";
  std::error_code ec;
  if (fs::exists(stagedVideo, ec)) {
    if (interrupted) {
      // A signal during ffmpeg: whatever it wrote is not the whole run.
      fs::rename(stagedVideo, staging() / "run.partial.mp4", ec);
      std::fprintf(stderr, "%s: interrupted while making the video: the partial video is %s\n", program,
                   (out() / "run.partial.mp4").string().c_str());
    } else if (render.videoFile().empty()) {
      fs::remove(stagedVideo, ec);  // ffmpeg failed: its output is no video of the run
    }
  }
  events_->close();
  summary.setEventsDropped(events_->dropped());
  summary.write(staging() / "summary.json", action.team(), scenarioName, action.contactSteps(), action.contactPairsTotal(),
                wallSeconds, interrupted);
  for (const std::string& removed : folder_.commit())
    std::fprintf(stderr, "%s: removed %s of an earlier run (this run made none)\n", program, removed.c_str());
  return interrupted;
}

void RunOutput::discard(const char* program) noexcept {
  folder_.discard();
  std::fprintf(stderr, "%s: this run's outputs were discarded; %s keeps what it held before\n", program, out().string().c_str());
}

}  // namespace formations::demo
