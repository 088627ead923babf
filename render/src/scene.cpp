#include <formations/render/scene.h>

#include <array>
#include <cmath>

namespace formations::render {
namespace {

Rgb fromHsv(double hueDegrees, double s, double v) {
  const double h = std::fmod(hueDegrees, 360.0) / 60.0;
  const double c = v * s, x = c * (1.0 - std::abs(std::fmod(h, 2.0) - 1.0)), m = v - c;
  double r = 0, g = 0, b = 0;
  if (h < 1) { r = c; g = x; }
  else if (h < 2) { r = x; g = c; }
  else if (h < 3) { g = c; b = x; }
  else if (h < 4) { g = x; b = c; }
  else if (h < 5) { r = x; b = c; }
  else { r = c; b = x; }
  return {static_cast<float>(r + m), static_cast<float>(g + m), static_cast<float>(b + m)};
}

}  // namespace

Rgb followerColour(std::size_t index) {
  // Tableau-like hues first (red and grey left out: red marks contacts, charcoal the leader).
  static constexpr std::array<Rgb, 8> kFirst{{{0.122f, 0.467f, 0.706f},
                                              {1.000f, 0.498f, 0.055f},
                                              {0.173f, 0.627f, 0.173f},
                                              {0.580f, 0.404f, 0.741f},
                                              {0.090f, 0.745f, 0.812f},
                                              {0.890f, 0.467f, 0.761f},
                                              {0.737f, 0.741f, 0.133f},
                                              {0.549f, 0.337f, 0.294f}}};
  if (index < kFirst.size()) return kFirst[index];
  // Then golden-angle hues kept 30° away from red, alternating saturation and value.
  const double hue = 30.0 + std::fmod(static_cast<double>(index) * 137.50776, 300.0);
  const bool odd = (index % 2) == 1;
  return fromHsv(hue, odd ? 0.55 : 0.75, odd ? 0.70 : 0.88);
}

Rgb leaderColour() { return {0.20f, 0.215f, 0.255f}; }

Rgb contactColour() { return {0.902f, 0.114f, 0.137f}; }

}  // namespace formations::render
