#include <formations/geometry/arc.h>

#include <cmath>

namespace formations::geometry {

double sinc(double x) noexcept {
  // Taylor series below the point where sin(x)/x loses digits; 1 − x²/6 + x⁴/120 is exact to
  // double precision for |x| < 1e-4 (the next term is below 1e-22).
  if (std::abs(x) < 1e-4) {
    const double x2 = x * x;
    return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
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
