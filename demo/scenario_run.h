#pragma once
/// @file
/// What formation_demo and formation_check share, so that both run a scenario the same way: the
/// command-line parser, SIGINT/SIGTERM, loading a scenario (bad input: exit 2), the Bullet world
/// with its FormationAction and plan checker, one step with the scenario's disturbances, and the
/// output folder (output budget, lock, staging in DIR/partial, telemetry, events, summary, commit).
#include <formations/bullet/dynamics_world.h>
#include <formations/bullet/formation_action.h>
#include <formations/bullet/plan_checker.h>
#include <formations/scenario/events_csv.h>
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include "output_budget.h"
#include "render_output.h"
#include "run_folder.h"
#include "telemetry_output.h"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionDispatcher.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletDynamics/ConstraintSolver/btSequentialImpulseConstraintSolver.h>
#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace formations::demo {

/// Exit code of both tools for bad usage, a bad scenario or an unusable output folder.
inline constexpr int kRunExitBadInput = 2;

// ----------------------------------------------------------------------------- command line

/// One flag of a tool whose parsed command line is an `Options`.
template <class Options>
struct CommandFlag {
  const char* name;   ///< "--out"
  const char* value;  ///< name of the value in the help text, or nullptr for a switch
  const char* help;   ///< help text
  std::function<void(Options&, const std::string&)> apply;  ///< records the value
};

/// "--a, --b, ...": the flags' names.
template <class Options>
std::string flagNames(const std::vector<CommandFlag<Options>>& flags) {
  std::string s;
  for (const auto& f : flags) s += (s.empty() ? "" : ", ") + std::string(f.name);
  return s;
}

/// The flags' help lines, the help text starting at column `column` (or two blanks after a
/// longer flag).
template <class Options>
std::string flagHelp(const std::vector<CommandFlag<Options>>& flags, std::size_t column) {
  std::string s;
  for (const auto& f : flags) {
    std::string left = std::string("  ") + f.name + (f.value ? std::string(" ") + f.value : "");
    left.resize(std::max<std::size_t>(left.size() + 2, column), ' ');
    s += left + f.help + "\n";
  }
  return s;
}

/// Parses argv: one positional SCENARIO (into `scenario`), flags as `--name VALUE` or
/// `--name=VALUE`, and `--` before a scenario path that starts with '-'. Returns the usage error
/// (the tool exits 2), or std::nullopt.
template <class Options>
std::optional<std::string> parseCommandLine(int argc, char** argv, const std::vector<CommandFlag<Options>>& flags, Options& o,
                                            std::optional<std::filesystem::path>& scenario) {
  bool positionalOnly = false;
  for (int k = 1; k < argc; ++k) {
    const std::string arg = argv[k];
    if (positionalOnly || arg.empty() || arg[0] != '-' || arg == "-") {
      if (scenario) return "more than one scenario given ('" + scenario->string() + "' and '" + arg + "')";
      scenario = std::filesystem::path(arg);
      continue;
    }
    if (arg == "--") {
      positionalOnly = true;
      continue;
    }
    const std::size_t eq = arg.find('=');
    const std::string name = arg.substr(0, eq);
    const CommandFlag<Options>* flag = nullptr;
    for (const auto& f : flags)
      if (name == f.name) flag = &f;
    if (!flag) return "unknown option '" + name + "' (valid options: " + flagNames(flags) + ")";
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
  return std::nullopt;
}

/// Prints "PROGRAM: MESSAGE" and "PROGRAM: try 'PROGRAM --help'" on stderr and returns 2.
int usageError(const char* program, const std::string& message);

/// Parses --threads: a whole number from 0 to 256 into `threads`, or the message naming the flag.
std::optional<std::string> parseThreads(const std::string& value, std::optional<int>& threads);

/// Parses --residency: `all` or `near` into `residency` (bullet::ActionOptions::residency), or
/// the message naming the flag.
std::optional<std::string> parseResidency(const std::string& value, bullet::Residency& residency);

/// Parses --max-output-bytes into `bytes` (output_budget.h), or the message naming the flag.
std::optional<std::string> parseMaxOutputBytes(const std::string& value, std::uint64_t& bytes);

// ----------------------------------------------------------------------------- signals

/// Records SIGINT and SIGTERM (no SA_RESTART: a blocking read ends with EINTR) from now on.
void installSignalHandlers();
/// The signal received since installSignalHandlers(), 0 if none.
int receivedSignal() noexcept;
/// "SIGINT", "SIGTERM" or "a signal".
const char* signalName(int signo) noexcept;
/// Holds SIGINT and SIGTERM pending from now on, so that what the run reports stays true.
void blockSignals();
/// Prints that a signal came before the first step (nothing was written) and returns 128 + it.
int interruptedBeforeRun(const char* program, const char* during);

// ----------------------------------------------------------------------------- loading

/// The assets folder: FORMATIONS_ASSETS_DIR from the environment, else the build's.
std::filesystem::path assetsDir();

/// Loads `file`. On bad input prints "PROGRAM: <file, JSON path, what is valid>" and sets
/// `exitCode` to 2; on a signal while loading (a FIFO that never delivers, a huge file), to
/// 128 + the signal. Returns the scenario, or std::nullopt with `exitCode` set.
std::optional<scenario::Scenario> loadScenarioForRun(const char* program, const std::filesystem::path& file, int& exitCode);

// ----------------------------------------------------------------------------- the world

/// The Bullet world of a run, built the same way by both tools so that their telemetry is the
/// same bytes: a discrete dynamics world (gravity -9.81 m/s² along z), the FormationAction of the
/// scenario's team, and the Bullet plan checker when the scenario asks for collision checking.
class RunWorld {
 public:
  /// Builds the world for `sc` (kept by reference for its disturbances) and adds the action with
  /// `residency`; misuse reports go to stderr as "PROGRAM: misuse: ...".
  RunWorld(const scenario::Scenario& sc, const char* program, bullet::Residency residency = bullet::Residency::kAll);
  ~RunWorld();
  RunWorld(const RunWorld&) = delete;
  RunWorld& operator=(const RunWorld&) = delete;

  /// The action that moves the team.
  bullet::FormationAction& action() noexcept { return action_; }
  const bullet::FormationAction& action() const noexcept { return action_; }
  /// The team in its current state.
  const Team& team() const noexcept { return action_.team(); }
  /// The plan checker (nullptr: the scenario turns collision checking off).
  const bullet::BulletPlanChecker* checker() const noexcept { return checker_ ? &*checker_ : nullptr; }

  /// One step of dt s: the scenario's disturbances due by the middle of the step, then one fixed
  /// Bullet substep. Throws std::runtime_error when Bullet did not run exactly one team step.
  void step();
  /// Takes the action out of the world (the team stops moving); the destructor does it too.
  void stop() noexcept;

 private:
  const scenario::Scenario& sc_;
  btDefaultCollisionConfiguration collisionConfig_;
  btCollisionDispatcher dispatcher_;
  /// A broadphase that predicts half a step of motion (set before any body is added). Every
  /// vehicle moves every step: leaves stretched half a box along their motion leave the tree a
  /// few times less often (a 10 000-vehicle world steps 1.8x faster; the contacts found are the
  /// same, tests/benchmarks BM_WorldStep/formation_predict).
  struct Broadphase : btDbvtBroadphase {
    Broadphase() { setVelocityPrediction(0.5); }
  };
  /// A world with gravity (set before any body is added), as bullet::DynamicsWorld: Bullet's
  /// velocity estimate for kinematic bodies leaves the vehicles out (the action sets theirs).
  struct World : bullet::DynamicsWorld {
    World(btDispatcher* d, btBroadphaseInterface* b, btConstraintSolver* s, btCollisionConfiguration* c)
        : bullet::DynamicsWorld(d, b, s, c) {
      setGravity(btVector3(0.0, 0.0, -9.81));
    }
  };
  Broadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  World world_;
  bullet::FormationAction action_;
  std::optional<bullet::BulletPlanChecker> checker_;
  std::size_t nextDisturbance_ = 0;
  std::int64_t steps_ = 0;
  bool added_ = false;
};

// ----------------------------------------------------------------------------- the output

/// The output folder cannot take this run (over budget, busy, unusable); the message names why
/// (the tools exit 2 and touch nothing).
using RunOutputError = RunFolderError;

/// One run's output folder: checked against the output budget (output_budget.h), locked and
/// staged (run_folder.h), with the telemetry and the events open in DIR/partial. Nothing reaches DIR before
/// commit(); a run that ends otherwise leaves DIR as it was.
class RunOutput {
 public:
  /// Refuses (RunOutputError, touching nothing) a run of `sc` estimated to write more than
  /// `maxBytes` or than the free space, or whose folder `out` is busy or unusable; then opens
  /// the telemetry. `scenarioFile` names the scenario in the budget's message, `advice` how the
  /// tool's user writes less.
  RunOutput(const std::filesystem::path& out, const std::filesystem::path& scenarioFile, const scenario::Scenario& sc,
            const TelemetrySettings& telemetry, const RenderSettings& render, std::uint64_t maxBytes,
            const BudgetAdvice& advice = {});

  /// The folder the user sees.
  const std::filesystem::path& out() const noexcept { return folder_.out(); }
  /// Where the run writes: DIR/partial.
  const std::filesystem::path& staging() const noexcept { return folder_.staging(); }
  /// The telemetry (in staging()).
  Telemetry& telemetry() noexcept { return *telemetry_; }
  /// events.csv (in staging()): write it with the team's state wherever the telemetry is offered
  /// one (step 0 and every step), before the team's events are cleared.
  scenario::EventWriter& events() noexcept { return *events_; }
  /// telemetry.csv, events.csv and summary.json as they are called once committed.
  std::filesystem::path csvPath() const { return out() / "telemetry.csv"; }
  std::filesystem::path eventsPath() const { return out() / "events.csv"; }
  std::filesystem::path summaryPath() const { return out() / "summary.json"; }

  /// Ends the run's output: blocks SIGINT and SIGTERM (the run's interrupt is now fixed), sets a
  /// video that ffmpeg did not finish aside (interrupted) or removes it (failed), closes
  /// events.csv, writes summary.json (with the events events.csv lacks, if any, recorded in
  /// `summary`), and commits the folder, printing what of an earlier run it removed. Call after
  /// the telemetry and `render` have finished. Returns whether the run was interrupted.
  bool commit(const char* program, scenario::SummaryBuilder& summary, const bullet::FormationAction& action,
              const std::string& scenarioName, double wallSeconds, const RenderOutput& render);
  /// Discards this run's outputs (DIR keeps the earlier run's files) and says so on stderr.
  void discard(const char* program) noexcept;

 private:
  RunFolder folder_;
  std::optional<Telemetry> telemetry_;
  std::optional<scenario::EventWriter> events_;
};

}  // namespace formations::demo
