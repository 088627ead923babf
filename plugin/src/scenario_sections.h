#pragma once
// Readers of the scenario's sections that have a shape of their own: a vehicle type, the
// leader's controller, a formation and a schedule entry.
#include "json_fields.h"

#include <formations/control/leader_controller.h>

#include <functional>
#include <memory>
#include <string>

namespace formations::scenario::detail {

/// The farthest a coordinate or distance may reach, m, as for poses (Team's limit).
constexpr double kMaxCoordinate = 1e9;

/// Makes a fresh leader controller of the scenario's kind and settings.
using ControllerFactory = std::function<std::shared_ptr<control::LeaderController>()>;

/// FieldReader plus the sections; `path` is the section's JSON path in each.
class SectionReader : public FieldReader {
 public:
  using FieldReader::FieldReader;

  /// vehicle_types.NAME: speed and curvature limits, body size, footprint, optional mesh.
  VehicleType vehicleType(const std::string& name, const Json& j, const std::string& path) const;
  /// leader.controller: {"kind": "script", ...} or {"kind": "waypoints", ...}.
  ControllerFactory controller(const Json& j, const std::string& path) const;
  /// formations.NAME: one [p, q] slot per follower, m.
  Formation formation(const std::string& name, const Json& j, const std::string& path) const;
  /// schedule[k]; the first entry (the initial formation) needs no "over".
  ScheduleEntry scheduleEntry(const Json& j, const std::string& path, bool first) const;
};

}  // namespace formations::scenario::detail
