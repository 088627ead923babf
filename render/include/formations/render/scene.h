#pragma once
/// @file
/// The plain scene description the renderer draws: vehicles, paths, markers and HUD text.
/// Knows nothing of Bullet or of the core; a demo fills it from the team's state each frame.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace formations::render {

/// A point in the ground plane, m, world frame (x east, y north).
struct Point2 {
  double x = 0.0;  ///< m, world frame
  double y = 0.0;  ///< m, world frame
};

/// A display colour, each channel in [0, 1] (sRGB as stored in the PNG).
struct Rgb {
  float r = 1.0f;  ///< red, [0, 1]
  float g = 1.0f;  ///< green, [0, 1]
  float b = 1.0f;  ///< blue, [0, 1]
};

/// Which mesh draws a vehicle (assets/meshes/aircraft.obj or car.obj).
enum class VehicleKind { kAircraft = 0, kCar = 1 };

/// One vehicle to draw, at its planar pose.
struct VehicleDraw {
  double x = 0.0;                        ///< footprint centre, m, world frame
  double y = 0.0;                        ///< footprint centre, m, world frame
  double theta = 0.0;                    ///< heading, rad, counter-clockwise from +x
  VehicleKind kind = VehicleKind::kCar;  ///< mesh to draw
  Rgb colour{};                          ///< body colour (see followerColour(), leaderColour())
  bool leader = false;                   ///< drawn with the leader's halo
  bool inContact = false;                ///< highlighted in contactColour()
  double length = 4.5;                   ///< drawn length along the heading, m
  double width = 1.8;                    ///< drawn width (car track, aircraft wing span), m
  std::string label;                     ///< short name drawn beside it ("L", "f0"), may be empty
};

/// A polyline in the ground plane with one colour: a trail, the leader path or a planned curve.
struct Polyline {
  std::vector<Point2> points;  ///< vertices, m, world frame, oldest first
  Rgb colour{};                ///< line colour
};

/// A ghost marker where a follower's formation slot is now.
struct SlotGhost {
  double x = 0.0;                        ///< slot footprint centre, m, world frame
  double y = 0.0;                        ///< slot footprint centre, m, world frame
  double theta = 0.0;                    ///< slot heading, rad, counter-clockwise from +x
  Rgb colour{};                          ///< the follower's colour
  double length = 4.5;                   ///< footprint length, m
  double width = 1.8;                    ///< footprint width, m
  VehicleKind kind = VehicleKind::kCar;  ///< silhouette drawn (the follower's mesh, flattened)
};

/// Everything drawn in one frame.
struct SceneSnapshot {
  double time = 0.0;                        ///< simulated time, s (shown in the HUD)
  std::string title;                        ///< first HUD line, e.g. the scenario name
  std::vector<VehicleDraw> vehicles;        ///< leader and followers, any order
  std::vector<Polyline> trails;             ///< past paths, oldest point first (drawn fading)
  Polyline leaderPath;                      ///< the recorded leader path
  std::vector<SlotGhost> slots;             ///< formation slot ghosts
  std::vector<Polyline> plannedCurves;      ///< planned (Hermite) curves of acquiring followers
  std::string formation;                    ///< formation name / transition for the HUD, may be empty
  double maxError = std::numeric_limits<double>::quiet_NaN();  ///< max position error, m; NaN hides it
  int contacts = -1;                        ///< vehicles in contact now; negative hides the line
  std::vector<std::string> hudLines;        ///< extra HUD lines (UTF-8), drawn after the above
};

/// The colour of follower `index` (0-based): distinct hues, none of them red or near the leader's.
Rgb followerColour(std::size_t index);
/// The leader's colour (dark charcoal), distinct from every followerColour().
Rgb leaderColour();
/// The colour of contact highlights (red).
Rgb contactColour();

}  // namespace formations::render
