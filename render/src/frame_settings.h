#pragma once
// What every pass of a frame reads: the renderer's options and the scales derived from them
// once, when the renderer is made.
#include <formations/render/camera.h>
#include <formations/render/renderer.h>
#include <formations/render/scene.h>

#include "math3d.h"

#include <cmath>

namespace formations::render::detail {

/// Key light from the north-west, high: shadows fall to the south-east (down-right top-down).
inline const Vec3 kLightDir = normalize({-0.42, 0.50, 0.86});

/// 1, 2 or 5 × 10^k: the largest such value not above x.
double niceBelow(double x);
/// 1, 2 or 5 × 10^k: the value nearest to x in ratio.
double niceNearest(double x);
/// 1, 2 or 5 × 10^k: the smallest such value not below x.
double niceAbove(double x);

/// Non-finite poses (a diverged simulation) are skipped rather than drawn as garbage.
inline bool finitePose(double x, double y, double theta) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(theta);
}

/// The options of a Renderer (paths resolved) and the sizes it draws at, fixed for its lifetime.
struct FrameSettings {
  RendererOptions options;
  double ui = 1.0;        ///< HUD scale, final pixels per layout pixel
  int ss = 1;             ///< supersampling factor of the whole frame
  int samples = 0;        ///< MSAA samples of the drawing framebuffer (0: single-sampled)
  bool layered = false;   ///< meshes go through the 2×2 supersampled layer
  int fbWidth = 0;        ///< drawing framebuffer width, pixels (width × ss)
  int fbHeight = 0;       ///< drawing framebuffer height, pixels (height × ss)

  /// The minor grid spacing drawn for `view`, m.
  double gridSpacing(const CameraView& view) const;
  /// How much a vehicle is enlarged so that it is at least minVehiclePixels long on screen.
  double vehicleScale(const VehicleDraw& v, double metresPerPixel) const;
};

}  // namespace formations::render::detail
