#pragma once
/// @file
/// Cameras: where the renderer looks from, fixed or following the team.
#include <formations/render/scene.h>

#include <array>
#include <string_view>
#include <vector>

namespace formations::render {

/// How the view looks at the ground.
enum class ViewStyle {
  kTopDown,  ///< orthographic, straight down, +x to the right and +y up in the image
  kOblique,  ///< perspective 3D, from above and behind the look-at point
};

/// One camera placement; the renderer draws exactly this view.
struct CameraView {
  ViewStyle style = ViewStyle::kTopDown;  ///< projection
  double centerX = 0.0;                   ///< look-at point (image centre), m, world frame
  double centerY = 0.0;                   ///< look-at point (image centre), m, world frame
  /// Half the visible ground height through the image centre, m (top-down: exactly; oblique:
  /// measured across the view direction at the look-at point).
  double halfHeight = 25.0;
  double azimuth = 1.5707963267948966;  ///< oblique: direction the camera looks, rad from +x
  double pitch = 0.87266462599716477;   ///< oblique: angle of the view below the horizon, rad
  double fovY = 0.69813170079773179;    ///< oblique: vertical field of view, rad

  /// Column-major OpenGL view-projection matrix for a `width`×`height` pixel image.
  std::array<float, 16> viewProjection(int width, int height) const;
  /// The camera position, m, world frame (z up).
  std::array<double, 3> eye() const;
  /// Pixel coordinates (origin at the top-left image corner, pixel centres at +0.5) of world
  /// point (x, y, z) in m; the pixel that contains it is (floor(x), floor(y)).
  Point2 worldToPixel(double x, double y, double z, int width, int height) const;
  /// Ground metres per image pixel at the look-at point, across the view direction.
  double metresPerPixel(int height) const { return 2.0 * halfHeight / height; }
};

/// What the camera follows.
enum class CameraMode {
  kFollow,    ///< tracks the team's bounding box, smoothly, keeping every vehicle in view
  kOverview,  ///< fits everything seen so far (vehicles and leader path); only zooms out
  kFixed,     ///< CameraOptions::fixed, unchanged
};

/// Settings of a Camera.
struct CameraOptions {
  CameraMode mode = CameraMode::kFollow;   ///< what to follow
  ViewStyle style = ViewStyle::kTopDown;   ///< projection
  double margin = 6.0;                      ///< free ground around the vehicles, m
  double minHalfHeight = 12.0;              ///< closest zoom, half the visible height, m
  double smoothingTime = 0.9;               ///< time constant of the critically damped follow, s
  double pitch = 0.87266462599716477;       ///< oblique view angle below the horizon, rad (50°)
  double fovY = 0.69813170079773179;        ///< oblique vertical field of view, rad (40°)
  double azimuth = 1.5707963267948966;      ///< oblique look direction, rad from +x (north)
  bool chase = false;  ///< oblique: look along the leader's smoothed heading instead of `azimuth`
  /// Follow: aim ahead of the team by its velocity (the per-axis median of the vehicles' motion
  /// since the last update, low-passed over smoothingTime) times the spring's lag, so that a team
  /// moving steadily stays centred instead of trailing by speed × smoothingTime. The median
  /// ignores a vehicle that jumps.
  bool leadCompensation = true;
  CameraView fixed{};  ///< the view in CameraMode::kFixed (its style is replaced by `style`)
};

/// A camera that moves smoothly with the team: a critically damped spring on the look-at point
/// and on the log of the zoom, with a dead band against zoom jitter, and a hard constraint that
/// widens the view at once if a vehicle would leave it.
class Camera {
 public:
  /// Uses `options`; the first update() places the camera without smoothing.
  explicit Camera(const CameraOptions& options = {});

  /// Advances by `dt` s of output time towards a view of `scene` for an image of width/height
  /// `aspect`, and returns the new view.
  const CameraView& update(const SceneSnapshot& scene, double dt, double aspect);
  /// The current view.
  const CameraView& view() const { return view_; }
  /// The options in use.
  const CameraOptions& options() const { return options_; }
  /// Forgets the motion so that the next update() places the camera without smoothing.
  void reset() {
    initialised_ = false;
    seenAny_ = false;
    lastPositions_.clear();
    leadVx_ = leadVy_ = 0.0;
  }

 private:
  struct Spring {
    double value = 0.0, velocity = 0.0;
    void step(double target, double omega, double dt);
  };
  void fit(const SceneSnapshot& scene, double aspect, double& cx, double& cy, double& half);
  void enforceVisible(const SceneSnapshot& scene, double aspect);
  void updateLead(const SceneSnapshot& scene, double dt);

  CameraOptions options_;
  CameraView view_;
  Spring x_, y_, logHalf_, heading_;
  std::vector<Point2> lastPositions_;  // vehicle positions at the last update (lead compensation)
  double leadVx_ = 0.0, leadVy_ = 0.0;  // low-passed team velocity, m/s
  double zoomTarget_ = 0.0;  // log of the half height the zoom spring is heading for
  bool initialised_ = false;
  bool seenAny_ = false;  // overview: the seen box below is valid
  double seenMinX_ = 0.0, seenMaxX_ = 0.0, seenMinY_ = 0.0, seenMaxY_ = 0.0;
};

/// Parses a --camera value: "follow", "overview" or "fixed", optionally with "-3d" for the
/// oblique view ("follow-3d"), or "chase-3d" (oblique, looking along the leader's heading).
/// Throws RenderError listing the valid values.
CameraOptions parseCameraSpec(std::string_view spec);

}  // namespace formations::render
