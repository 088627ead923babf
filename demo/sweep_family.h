#pragma once
/// @file
/// formation_sweep's scene families: seeded acquisition scenes of one size, start kind, vehicle
/// type and leader path, written as scenario JSON so that every scene of a sweep can be run
/// again on its own by formation_demo or formation_check.
#include <formations/plan_checker.h>
#include <formations/team_spec.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace formations::demo {

/// How the followers start.
enum class SweepStart : std::uint8_t {
  kScattered,  ///< random poses behind and beside the leader, three vehicle lengths apart, headings in ±1.3 rad
  kPacked,     ///< a block of rows, bodies a fraction of a length apart, headings close to the leader's
};
/// The vehicle type of the whole team.
enum class SweepVehicle : std::uint8_t {
  kCar,       ///< 4.5 × 1.8 m, u in [2, 15] m/s, |K| <= 0.2 1/m; leader at 8 m/s
  kAircraft,  ///< 17 × 17 m, u in [30, 120] m/s, |K| <= 0.01 1/m; leader at 60 m/s
};
/// The leader's path.
enum class SweepLeader : std::uint8_t {
  kStraight,  ///< K = 0
  kTurning,   ///< a tenth of the vehicle's K_max, to the left
};

/// One family of scenes: every seed gives one scene of it.
struct SweepFamily {
  int followers = 10;                              ///< followers, 1..1000, in a grid formation
  SweepStart start = SweepStart::kScattered;
  SweepVehicle vehicle = SweepVehicle::kCar;
  SweepLeader leader = SweepLeader::kStraight;
  double duration = 120.0;                         ///< simulated time of each run, s
};

/// The run settings a sweep writes into each scene, as the scenario keys of the same meaning.
struct SweepSettings {
  int threads = 1;                                                 ///< "threads"
  std::size_t parallelMinFollowers = TeamSpec{}.parallelMinFollowers;  ///< "parallel_min_followers"
  int planBudget = TeamSpec{}.planBudget;                          ///< "plan_budget"
  /// "collision_inflation" is this times kDefaultInflationFraction.
  double inflationScale = 1.0;
};

/// The largest SweepSettings::inflationScale: the inflation fraction it gives is at most
/// kMaxInflationFraction.
constexpr double kMaxInflationScale = kMaxInflationFraction / kDefaultInflationFraction;

/// "car-scattered-straight-10": the family's name in the CSV and the scene names.
std::string familyName(const SweepFamily& family);

/// The words the command line takes for each enum, and their parse (std::nullopt: not one of them).
const char* toString(SweepStart s) noexcept;
const char* toString(SweepVehicle v) noexcept;
const char* toString(SweepLeader l) noexcept;
std::optional<SweepStart> parseSweepStart(const std::string& s) noexcept;
std::optional<SweepVehicle> parseSweepVehicle(const std::string& s) noexcept;
std::optional<SweepLeader> parseSweepLeader(const std::string& s) noexcept;

/// The scenario JSON of the family's scene for `seed`: dt 1/60 s, a grid formation taken at
/// t = 0, the followers placed from the seed, collision checking as asked, and `settings`.
std::string sweepScenarioJson(const SweepFamily& family, std::uint64_t seed, bool collisionChecking, const SweepSettings& settings);

}  // namespace formations::demo
