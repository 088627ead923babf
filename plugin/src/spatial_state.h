#pragma once
/// @file FormationAction's spatial bookkeeping: which vehicles are resident (Residency::kNear),
/// the grid over every vehicle that residency and the action's queries use, and the broadphase
/// leaf boxes the action keeps for its bodies.
#include "vehicle_grid.h"

#include <formations/bullet/formation_action.h>

#include <LinearMath/btVector3.h>

#include <array>
#include <cstdint>
#include <vector>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace detail {

/// Added to the residency margin on top of a substep of motion, m.
constexpr double kResidencyMargin = 0.25;
/// How much farther than the entry margin a resident vehicle must be from everything to leave, m.
constexpr double kResidencyHysteresis = 1.0;
/// Substeps of motion a broadphase leaf covers ahead of its vehicle (at most half its length).
constexpr double kLeafSteps = 8.0;

struct SpatialState {
  // Per body (leader first, as FormationAction::bodies_).
  std::vector<std::uint16_t> type;     // vehicle type index
  std::vector<char> resident;          // kept in the world by the action
  std::vector<char> enter, keep;       // this update: within the entry / the leaving margin of something
  std::vector<btVector3> leafMin, leafMax;  // the box last given to the broadphase (empty: none)
  std::vector<std::uint32_t> residents;     // indices of resident bodies (kNear), any order
  std::vector<std::uint32_t> slot;          // per body: its place in `residents`
  // Per vehicle type: half extents along the heading, across it and upwards, m.
  std::vector<std::array<double, 3>> half;
  double maxSpeed = 0.0;   // largest corner speed of any vehicle at its limits, m/s
  double maxExtent = 0.0;  // largest side of any vehicle's bounding box in the plane, m
  bool dbvt = false;       // the world's broadphase is a btDbvtBroadphase
  double dt = 1.0 / 60.0;  // the last substep, s
  // The grid over every vehicle's box at the poses it was built for.
  mutable VehicleGrid grid;
  mutable std::vector<Box2> boxes;
  mutable std::int64_t gridStamp = -1;  // teamSteps when the grid was built
  std::int64_t teamSteps = 0;           // team steps (and pose writes) since construction
  mutable std::vector<VehicleId> scratch;
};

}  // namespace detail
}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
