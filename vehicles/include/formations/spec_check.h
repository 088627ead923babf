#pragma once
/// @file
/// Validation of a TeamSpec without building a team (no state, no threads).
#include <formations/team_spec.h>

namespace formations {

/// Checks `spec` exactly as Team's constructor does: throws ConfigError naming the bad field
/// (JSON-style path) and what would be valid; returns if a Team can be built from it.
void checkSpec(const TeamSpec& spec);

}  // namespace formations
