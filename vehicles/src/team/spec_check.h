#pragma once
// What the checks of a TeamSpec derive, for Team's constructor (spec_check.cpp).
#include "team/internal.h"

#include <vector>

namespace formations::detail {

/// What a valid spec determines before any state exists.
struct SpecFacts {
  int leaderType = 0;                  ///< index into TeamSpec::vehicleTypes
  std::vector<int> types;              ///< per follower, its vehicle type
  int formation = 0;                   ///< the initial formation (the schedule's first entry)
  std::vector<PendingSwitch> pending;  ///< the schedule's later entries
  control::AdmissibleLeaderSet admissible;  ///< narrowed to the clearance bound
  TeamClearance clearance;
  double minP = 0.0;                   ///< smallest slot p of every formation, m
};

/// Throws ConfigError("threads", ...) unless threads is in [0, 256].
void checkThreads(int threads);

/// Checks `spec` as Team's constructor does (throws ConfigError naming the bad field) and returns
/// what it derived.
SpecFacts checkSpecFacts(const TeamSpec& spec);

}  // namespace formations::detail
