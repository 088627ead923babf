#include <formations/geometry/arc.h>

#include <cmath>

namespace formations::geometry {

double sinc(double x) noexcept {
  // Below 0.1 (every arc a step drives: |K·L| is a few hundredths) its Taylor series to x⁸,
  // whose next term is below 2.5e-18: as exact as sin(x)/x, at a fraction of a sin call, and
  // without sin(x)/x's loss of digits near 0.
  if (std::abs(x) < 0.1) {
    const double x2 = x * x;
    return 1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0))));
  }
  return std::sin(x) / x;
}

Pose2 advanceArc(const Pose2& start, double K, double L) noexcept {
  const double phi = K * L;
  const double chord = L * sinc(0.5 * phi);
  const double dir = start.theta + 0.5 * phi;
  return {start.x + chord * std::cos(dir), start.y + chord * std::sin(dir), start.theta + phi};
}

Eigen::Vector2d arcOffset(double K, double s, double q) noexcept {
  const double phi = s * K;
  const double half = 0.5 * phi;
  return {s * sinc(phi) - q * std::sin(phi), s * std::sin(half) * sinc(half) + q * std::cos(phi)};
}

}  // namespace formations::geometry
