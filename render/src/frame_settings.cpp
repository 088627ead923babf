#include "frame_settings.h"

#include <algorithm>

namespace formations::render::detail {

double niceBelow(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x) return m * p;
  return p;
}

double niceNearest(double x) {
  const double below = niceBelow(x), above = niceAbove(x);
  return x / below <= above / x ? below : above;
}

double niceAbove(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= x * (1.0 - 1e-12)) return m * p;
  return 10.0 * p;
}

double FrameSettings::gridSpacing(const CameraView& view) const {
  if (options.gridSpacing > 0.0) return options.gridSpacing;
  // Minor lines at least 28 layout pixels apart.
  return niceAbove(28.0 * ui * view.metresPerPixel(options.height));
}

double FrameSettings::vehicleScale(const VehicleDraw& v, double metresPerPixel) const {
  if (options.minVehiclePixels <= 0.0 || v.length <= 0.0) return 1.0;
  return std::max(1.0, options.minVehiclePixels * ui * metresPerPixel / v.length);
}

}  // namespace formations::render::detail
