#pragma once
/// @file
/// formation_check's checks: what a user states about a scenario run (no contact, every
/// follower in formation by a time, error bounds; never a limit breach) and the observer that
/// records, step by step, what those checks need. Each failure is one line naming the vehicle,
/// the time and the value.
#include <formations/bullet/formation_action.h>
#include <formations/scenario/telemetry.h>
#include <formations/team.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace formations::demo {

/// formation_check's exit codes (documented in its --help and the README).
enum ExitCode : int {
  kExitPass = 0,             ///< every stated check holds
  kExitRuntime = 1,          ///< runtime failure (I/O during the run, internal error)
  kExitBadInput = 2,         ///< bad argument, scenario or golden file (the message names it)
  kExitContact = 3,          ///< two vehicles touched (with --no-contacts)
  kExitLimitBreach = 4,      ///< a follower control left its vehicle's limits (always checked)
  kExitFormationLate = 5,    ///< some follower was not static in its slot by --formation-by
  kExitErrorBound = 6,       ///< a static or switching position error exceeded its bound
  kExitGoldenMismatch = 7,   ///< the telemetry differs from the golden file
};

/// What a run must satisfy: formation_check's options.
struct CheckSpec {
  bool noContacts = false;                ///< --no-contacts: no two vehicle bodies may overlap
  std::optional<double> formationBy;      ///< --formation-by S: every follower static in its slot from t <= S on, s
  std::optional<double> maxStaticError;   ///< --max-static-error M: largest err_pos while static, m
  std::optional<double> maxSwitchError;   ///< --max-switch-error M: largest err_pos while switching, m
  /// --debug-limits-scale F (a testing aid, 0 < F <= 1): the limits the checker enforces on
  /// every follower's controls shrink about their middle, u in [c − F·h, c + F·h] with c, h the
  /// centre and half-width of [u_min, u_max], and |K| <= F·K_max, so that a valid scene can be
  /// made to "breach" them. 1: the vehicle types' own limits.
  double limitsScale = 1.0;
};

/// Which check a failure belongs to, in the order that picks the exit code when several fail.
enum class CheckKind : std::uint8_t { kLimit, kContact, kFormation, kStaticError, kSwitchError, kGolden };
/// The word formation_check prints for a check: `limit`, `contact`, `formation`, `static error`,
/// `switch error`, `golden`.
const char* toString(CheckKind kind) noexcept;
/// The exit code of a failure of `kind`.
ExitCode exitCodeOf(CheckKind kind) noexcept;

/// One failed check: printed as "FAIL <kind>: <vehicle> at t = <t> s: <text>".
struct Failure {
  CheckKind kind = CheckKind::kLimit;
  std::string vehicle;  ///< `leader`, `f3`, `f0 and f1`, or `telemetry` for the file as a whole
  double t = 0.0;       ///< simulated time the failure is located at, s
  std::string text;     ///< the value and the bound it broke
};
/// The line formation_check prints for `failure` (without the program name).
std::string formatFailure(const Failure& failure);
/// The exit code of a set of failures: that of the first kind, in CheckKind order, that failed;
/// kExitPass when there is none.
ExitCode exitCodeOf(const std::vector<Failure>& failures) noexcept;

/// A vehicle's name as in telemetry.csv: −1 `leader`, i `f<i>`.
std::string vehicleName(bullet::VehicleId id);

/// The largest value of something over a run, and where it was.
struct Extreme {
  double value = 0.0;  ///< the largest value (0 before any)
  double t = 0.0;      ///< time of the observed state it was met in, s
  bool seen = false;   ///< at least one state was observed
};

/// Records what the checks need, from the team's state after every step (and step 0).
class RunObserver {
 public:
  /// For a team of `team`'s followers, checking the controls against limits scaled by
  /// `spec.limitsScale`.
  RunObserver(const Team& team, const CheckSpec& spec);
  /// Records the team's current state, its new events (call before clearing them) and the
  /// action's contacts, which Bullet found between the poses at `contactTime` (s): the poses of
  /// the step before, for contacts found while stepping.
  void observe(const Team& team, const std::vector<bullet::VehicleContact>& contacts, double contactTime);
  /// Records contacts only (those of a last collision pass over the final poses at `t`, s).
  void observeContacts(const std::vector<bullet::VehicleContact>& contacts, double t);

  /// The failures of `spec` in what was observed, at most `maxPerKind` lines per kind (then one
  /// line counting the rest).
  std::vector<Failure> failures(const CheckSpec& spec, std::size_t maxPerKind = 20) const;

  /// The formation time of the observed states.
  const scenario::FormationTime& formation() const noexcept { return formation_; }
  /// Largest err_pos of follower i while static (m).
  const Extreme& maxStaticError(std::size_t i) const { return static_[i]; }
  /// Largest err_pos of follower i while switching (m).
  const Extreme& maxSwitchError(std::size_t i) const { return switching_[i]; }
  /// Vehicle pairs that touched at some time.
  std::size_t contactPairs() const noexcept { return contacts_.size(); }
  /// Follower control pieces out of limits: the team's own count (every piece of every step).
  std::int64_t teamLimitViolations() const noexcept { return teamViolations_; }
  /// Steps in which some follower's controls were outside the (scaled) limits, by the checker's own test.
  std::int64_t limitBreachSteps() const noexcept { return breachSteps_; }
  /// Followers.
  std::size_t followers() const noexcept { return static_.size(); }

 private:
  struct Breach {
    double t = 0.0;          // first breach, s
    std::string text;        // its controls and the bound they broke
    std::int64_t count = 0;  // steps (checker) and pieces (the team's events) out of limits
  };
  struct Contact {
    double first = 0.0, last = 0.0;  // times of the first and last touching poses, s
    std::int64_t steps = 0;          // collision passes in which the pair touched
    double firstDepth = 0.0;         // penetration at the first touch, m
    Extreme deepest;                 // deepest penetration, m
  };
  struct Band {
    double uLo = 0.0, uHi = 0.0, kMax = 0.0;
  };

  std::vector<Band> limits_;  // per vehicle type, scaled
  std::vector<Extreme> static_, switching_;
  std::map<std::pair<int, int>, Contact> contacts_;
  std::map<std::size_t, Breach> breaches_;  // per follower
  scenario::FormationTime formation_;
  std::vector<FollowerMode> lastMode_;
  std::int64_t teamViolations_ = 0, breachSteps_ = 0;
  double endTime_ = 0.0;
  double scale_ = 1.0;
};

}  // namespace formations::demo
