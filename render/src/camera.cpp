#include <formations/render/camera.h>
#include <formations/render/error.h>

#include "math3d.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace formations::render {
namespace {

using detail::Mat4;

// Top-down: the eye is this far above the ground; the depth range covers any vehicle height.
double topDownEyeHeight(double halfHeight) { return std::max(500.0, 4.0 * halfHeight); }

double obliqueDistance(const CameraView& v) { return v.halfHeight / std::tan(v.fovY / 2.0); }

Mat4 viewProjectionMatrix(const CameraView& v, int width, int height) {
  const double aspect = static_cast<double>(width) / std::max(1, height);
  if (v.style == ViewStyle::kTopDown) {
    const double h = topDownEyeHeight(v.halfHeight);
    const Mat4 view = detail::lookAt({v.centerX, v.centerY, h}, {v.centerX, v.centerY, 0.0}, {0.0, 1.0, 0.0});
    const double hh = v.halfHeight, hw = v.halfHeight * aspect;
    return detail::multiply(detail::ortho(-hw, hw, -hh, hh, 1.0, 2.0 * h), view);
  }
  const double d = obliqueDistance(v);
  const std::array<double, 3> eye = v.eye();
  const Mat4 view = detail::lookAt(eye, {v.centerX, v.centerY, 0.0}, {0.0, 0.0, 1.0});
  return detail::multiply(detail::perspective(v.fovY, aspect, 0.02 * d, 60.0 * d), view);
}

// The angle b closest to a that equals b modulo 2π.
double unwrapNear(double a, double b) {
  return a + std::remainder(b - a, 2.0 * detail::kPi);
}

}  // namespace

std::array<float, 16> CameraView::viewProjection(int width, int height) const {
  return detail::toFloat(viewProjectionMatrix(*this, width, height));
}

std::array<double, 3> CameraView::eye() const {
  if (style == ViewStyle::kTopDown) return {centerX, centerY, topDownEyeHeight(halfHeight)};
  const double d = obliqueDistance(*this);
  const double c = std::cos(pitch);
  return {centerX - d * c * std::cos(azimuth), centerY - d * c * std::sin(azimuth), d * std::sin(pitch)};
}

Point2 CameraView::worldToPixel(double x, double y, double z, int width, int height) const {
  const auto clip = detail::transform(viewProjectionMatrix(*this, width, height), x, y, z);
  const double nx = clip[0] / clip[3], ny = clip[1] / clip[3];
  return {(nx * 0.5 + 0.5) * width, (0.5 - ny * 0.5) * height};
}

void Camera::Spring::step(double target, double omega, double dt) {
  // Exact critically damped response to a target held constant over dt (no overshoot, no jitter).
  const double e = std::exp(-omega * dt);
  const double change = value - target;
  const double temp = (velocity + omega * change) * dt;
  velocity = (velocity - omega * temp) * e;
  value = target + (change + temp) * e;
}

Camera::Camera(const CameraOptions& options) : options_(options) {
  view_ = options.mode == CameraMode::kFixed ? options.fixed : CameraView{};
  view_.style = options.style;
  view_.pitch = options.pitch;
  view_.fovY = options.fovY;
  view_.azimuth = options.azimuth;
  if (options.mode == CameraMode::kFixed) view_.azimuth = options.fixed.azimuth;
}

void Camera::fit(const SceneSnapshot& scene, double aspect, double& cx, double& cy, double& half) {
  // Extents are measured along the image axes: x/y for top-down, right/forward for oblique.
  const double az = view_.style == ViewStyle::kOblique ? view_.azimuth : detail::kPi / 2.0;
  const double rx = std::sin(az), ry = -std::cos(az), fx = std::cos(az), fy = std::sin(az);
  double minU = std::numeric_limits<double>::infinity(), maxU = -minU, minV = minU, maxV = -minU;
  auto add = [&](double x, double y, double r) {
    const double u = x * rx + y * ry, v = x * fx + y * fy;
    minU = std::min(minU, u - r);
    maxU = std::max(maxU, u + r);
    minV = std::min(minV, v - r);
    maxV = std::max(maxV, v + r);
  };
  for (const VehicleDraw& v : scene.vehicles) {
    if (std::isfinite(v.x) && std::isfinite(v.y)) add(v.x, v.y, 0.5 * std::max(v.length, v.width));
  }
  if (options_.mode == CameraMode::kOverview) {
    for (const Point2& p : scene.leaderPath.points) {
      if (std::isfinite(p.x) && std::isfinite(p.y)) add(p.x, p.y, 0.0);
    }
    if (seenAny_) {
      add(seenMinX_, seenMinY_, 0.0);
      add(seenMaxX_, seenMaxY_, 0.0);
      add(seenMinX_, seenMaxY_, 0.0);
      add(seenMaxX_, seenMinY_, 0.0);
    }
  }
  if (!(minU <= maxU)) {  // nothing to look at: stay where we are
    cx = view_.centerX;
    cy = view_.centerY;
    half = std::max(view_.halfHeight, options_.minHalfHeight);
    return;
  }
  const double u = 0.5 * (minU + maxU), v = 0.5 * (minV + maxV);
  cx = u * rx + v * fx;
  cy = u * ry + v * fy;
  const double halfU = 0.5 * (maxU - minU) + options_.margin;
  const double halfV = 0.5 * (maxV - minV) + options_.margin;
  half = std::max({halfV, halfU / aspect, options_.minHalfHeight});
}

void Camera::enforceVisible(const SceneSnapshot& scene, double aspect) {
  // Hard constraint: every vehicle footprint inside 92 % of the image, widening at once if not.
  constexpr double kInside = 0.92;
  const int h = 1000, w = std::max(1, static_cast<int>(std::lround(1000 * aspect)));
  for (int iteration = 0; iteration < 60; ++iteration) {
    double worst = 0.0;
    for (const VehicleDraw& v : scene.vehicles) {
      if (!std::isfinite(v.x) || !std::isfinite(v.y)) continue;
      const double r = 0.5 * std::max(v.length, v.width);
      for (const auto& [dx, dy] : {std::pair{r, r}, std::pair{-r, r}, std::pair{r, -r}, std::pair{-r, -r}}) {
        const Point2 p = view_.worldToPixel(v.x + dx, v.y + dy, 0.0, w, h);
        worst = std::max({worst, std::abs(p.x / w - 0.5) * 2.0, std::abs(p.y / h - 0.5) * 2.0});
      }
    }
    if (!(worst > kInside)) return;
    view_.halfHeight *= view_.style == ViewStyle::kTopDown ? worst / kInside : 1.05;
    logHalf_.value = std::log(view_.halfHeight);
    logHalf_.velocity = std::max(logHalf_.velocity, 0.0);
    zoomTarget_ = std::max(zoomTarget_, logHalf_.value);
    if (view_.style == ViewStyle::kTopDown) return;
  }
}

void Camera::updateLead(const SceneSnapshot& scene, double dt) {
  // The team's velocity as the per-axis median of the vehicles' displacements: a vehicle that
  // jumps (a disturbance, a respawn) does not move the camera's aim.
  const std::size_t n = scene.vehicles.size();
  if (lastPositions_.size() == n && dt > 0.0) {
    std::vector<double> vx, vy;
    vx.reserve(n);
    vy.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleDraw& v = scene.vehicles[i];
      const Point2& p = lastPositions_[i];
      if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(p.x) || !std::isfinite(p.y)) continue;
      vx.push_back((v.x - p.x) / dt);
      vy.push_back((v.y - p.y) / dt);
    }
    if (!vx.empty()) {
      auto median = [](std::vector<double>& a) {
        const std::size_t m = a.size() / 2;
        std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(m), a.end());
        double mid = a[m];
        if (a.size() % 2 == 0) mid = 0.5 * (mid + *std::max_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(m)));
        return mid;
      };
      const double alpha = 1.0 - std::exp(-dt / std::max(1e-3, options_.smoothingTime));
      leadVx_ += alpha * (median(vx) - leadVx_);
      leadVy_ += alpha * (median(vy) - leadVy_);
    }
  }
  lastPositions_.resize(n);
  for (std::size_t i = 0; i < n; ++i) lastPositions_[i] = {scene.vehicles[i].x, scene.vehicles[i].y};
}

const CameraView& Camera::update(const SceneSnapshot& scene, double dt, double aspect) {
  if (options_.mode == CameraMode::kFixed) return view_;
  if (options_.mode == CameraMode::kOverview) {
    for (const VehicleDraw& v : scene.vehicles) {
      if (!std::isfinite(v.x) || !std::isfinite(v.y)) continue;
      if (!seenAny_) {
        seenMinX_ = seenMaxX_ = v.x;
        seenMinY_ = seenMaxY_ = v.y;
        seenAny_ = true;
      }
      seenMinX_ = std::min(seenMinX_, v.x);
      seenMaxX_ = std::max(seenMaxX_, v.x);
      seenMinY_ = std::min(seenMinY_, v.y);
      seenMaxY_ = std::max(seenMaxY_, v.y);
    }
  }
  if (options_.chase && options_.style == ViewStyle::kOblique) {
    for (const VehicleDraw& v : scene.vehicles) {
      if (!v.leader || !std::isfinite(v.theta)) continue;
      if (!initialised_) {
        heading_ = Spring{v.theta, 0.0};
      } else {
        heading_.step(unwrapNear(heading_.value, v.theta), 1.0 / std::max(1e-3, options_.smoothingTime), dt);
      }
    }
    view_.azimuth = heading_.value;
  }
  double cx = 0.0, cy = 0.0, half = 0.0;
  fit(scene, aspect, cx, cy, half);
  if (options_.mode == CameraMode::kFollow && options_.leadCompensation) {
    updateLead(scene, dt);
    // A critically damped spring trails a target moving at v by 2v/ω = v·smoothingTime; the
    // target is taken at the end of each update interval and held over it, which gains dt/2.
    const double lag = std::max(0.0, std::max(1e-3, options_.smoothingTime) - 0.5 * dt);
    cx += leadVx_ * lag;
    cy += leadVy_ * lag;
  }
  const double logHalf = std::log(half);
  if (!initialised_) {
    x_ = Spring{cx, 0.0};
    y_ = Spring{cy, 0.0};
    logHalf_ = Spring{logHalf, 0.0};
    zoomTarget_ = logHalf;
    initialised_ = true;
  } else {
    const double omega = 2.0 / std::max(1e-3, options_.smoothingTime);
    x_.step(cx, omega, dt);
    y_.step(cy, omega, dt);
    // Dead band: zoom out as soon as more room is needed, zoom in only after a clear drop.
    if (logHalf > zoomTarget_) {
      zoomTarget_ = logHalf;
    } else if (logHalf < zoomTarget_ - std::log(1.3)) {
      zoomTarget_ = logHalf + std::log(1.1);
    }
    if (options_.mode == CameraMode::kOverview) zoomTarget_ = std::max(zoomTarget_, logHalf);
    logHalf_.step(zoomTarget_, omega, dt);
  }
  view_.centerX = x_.value;
  view_.centerY = y_.value;
  view_.halfHeight = std::exp(logHalf_.value);
  enforceVisible(scene, aspect);
  return view_;
}

CameraOptions parseCameraSpec(std::string_view spec) {
  CameraOptions options;
  std::string base(spec);
  const std::string suffix = "-3d";
  if (base.size() > suffix.size() && base.compare(base.size() - suffix.size(), suffix.size(), suffix) == 0) {
    options.style = ViewStyle::kOblique;
    base.resize(base.size() - suffix.size());
  }
  if (base == "follow") {
    options.mode = CameraMode::kFollow;
  } else if (base == "overview") {
    options.mode = CameraMode::kOverview;
  } else if (base == "fixed") {
    options.mode = CameraMode::kFixed;
  } else if (base == "chase" && options.style == ViewStyle::kOblique) {
    options.mode = CameraMode::kFollow;
    options.chase = true;
  } else {
    throw RenderError("--camera: unknown value '" + std::string(spec) +
                      "'; valid: follow, overview, fixed, follow-3d, overview-3d, fixed-3d, chase-3d");
  }
  return options;
}

}  // namespace formations::render
