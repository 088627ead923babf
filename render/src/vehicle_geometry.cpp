#include "vehicle_geometry.h"

#include <algorithm>
#include <cmath>

namespace formations::render::detail {

VehicleGeometry::VehicleGeometry(const std::string& meshDir)
    : meshes_{loadMesh(meshDir + "/aircraft.obj"), loadMesh(meshDir + "/car.obj")} {}

VehicleGeometry::Placement VehicleGeometry::place(const FrameSettings& s, VehicleKind kind, double x, double y,
                                                  double theta, double length, double width, double scale) const {
  const MeshData& m = mesh(kind);
  const double z = kind == VehicleKind::kAircraft ? s.options.aircraftAltitude * length * scale : 0.0;
  return {x, y, z, std::cos(theta), std::sin(theta), length * scale / m.length, width * scale / m.width};
}

double VehicleGeometry::drawnTop(const FrameSettings& s, const VehicleDraw& v, double scale) const {
  const MeshData& m = mesh(v.kind);
  return (v.kind == VehicleKind::kAircraft ? s.options.aircraftAltitude * v.length * scale : 0.0) +
         m.height * v.length * scale / m.length;
}

// A mesh flattened onto the ground, straight down (slot ghosts) or along the key light (planar
// shadows), in `colour`: for each convex part, the convex hull of its projected positions as a
// fan. That is the part's exact silhouette, in a few large triangles instead of its many small
// faces (llvmpipe's cost goes with triangles and the 4×4 blocks each touches).
void VehicleGeometry::appendFlat(const MeshData& mesh, const Placement& p, bool alongLight, const Rgba& colour) {
  const double kx = alongLight ? kLightDir[0] / kLightDir[2] : 0.0, ky = alongLight ? kLightDir[1] / kLightDir[2] : 0.0;
  hullStarts_.clear();
  hulls_.clear();
  for (const std::vector<std::uint32_t>& part : mesh.parts) {  // largest first
    hullInput_.clear();
    for (std::uint32_t i : part) {
      const float* in = mesh.positions.data() + 3 * static_cast<std::size_t>(i);
      const double lx = p.sx * in[0], ly = p.sy * in[1], z = p.pz + p.sx * in[2];
      hullInput_.push_back({p.px + p.c * lx - p.s * ly - kx * z, p.py + p.s * lx + p.c * ly - ky * z});
    }
    convexHull(hullInput_, hull_);
    if (hull_.size() < 3) continue;
    // A part inside the silhouette of an earlier one (a window on the body) adds nothing.
    bool covered = false;
    for (std::size_t h = 0; h < hullStarts_.size() && !covered; ++h) {
      const std::size_t a = hullStarts_[h], b = h + 1 < hullStarts_.size() ? hullStarts_[h + 1] : hulls_.size();
      covered = std::all_of(hull_.begin(), hull_.end(), [&](const Point2& q) {
        for (std::size_t e = a; e < b; ++e) {
          const Point2& u = hulls_[e];
          const Point2& v = hulls_[e + 1 < b ? e + 1 : a];
          if ((v.x - u.x) * (q.y - u.y) - (v.y - u.y) * (q.x - u.x) < -1e-9) return false;
        }
        return true;
      });
    }
    if (covered) continue;
    hullStarts_.push_back(hulls_.size());
    hulls_.insert(hulls_.end(), hull_.begin(), hull_.end());
    const auto base = static_cast<std::uint32_t>(vertices_.size() / kFloatsPerVertex);
    for (const Point2& q : hull_) {
      vertices_.insert(vertices_.end(), {static_cast<float>(q.x), static_cast<float>(q.y), 0.0f, 0.0f, 0.0f, 1.0f,
                                         colour.r, colour.g, colour.b, colour.a, 0.0f});
    }
    for (std::uint32_t k = 1; k + 1 < hull_.size(); ++k) indices_.insert(indices_.end(), {base, base + k, base + k + 1});
  }
}

// A lit mesh: tinted faces take the vehicle colour, contact adds a red glow.
void VehicleGeometry::appendLit(const MeshData& mesh, const Placement& p, const Rgb& colour, bool contact) {
  constexpr int F = MeshData::kFloatsPerVertex;
  const std::size_t first = vertices_.size(), n = mesh.vertices.size() / F;
  const auto base = static_cast<std::uint32_t>(first / kFloatsPerVertex);
  vertices_.resize(first + n * kFloatsPerVertex);
  float* out = vertices_.data() + first;
  const float emissive = contact ? 0.30f : 0.0f;
  // Normals of a scaled mesh transform by the inverse scale, then the yaw.
  const double isx = 1.0 / p.sx, isy = 1.0 / p.sy;
  const float* v = mesh.vertices.data();
  for (std::size_t i = 0; i < n; ++i, v += F, out += kFloatsPerVertex) {
    const double lx = p.sx * v[0], ly = p.sy * v[1];
    const double nx = v[3] * isx, ny = v[4] * isy;
    const float tint = v[9];
    out[0] = static_cast<float>(p.px + p.c * lx - p.s * ly);
    out[1] = static_cast<float>(p.py + p.s * lx + p.c * ly);
    out[2] = static_cast<float>(p.pz + p.sx * v[2]);
    out[3] = static_cast<float>(p.c * nx - p.s * ny);
    out[4] = static_cast<float>(p.s * nx + p.c * ny);
    out[5] = static_cast<float>(v[5] * isx);
    out[6] = v[6] + (v[6] * colour.r - v[6]) * tint;
    out[7] = v[7] + (v[7] * colour.g - v[7]) * tint;
    out[8] = v[8] + (v[8] * colour.b - v[8]) * tint;
    out[9] = 1.0f;
    out[10] = emissive;
  }
  const std::size_t at = indices_.size();
  indices_.resize(at + mesh.indices.size());
  for (std::size_t i = 0; i < mesh.indices.size(); ++i) indices_[at + i] = base + mesh.indices[i];
}

VehicleGeometry::Ranges VehicleGeometry::build(const FrameSettings& s, const SceneSnapshot& scene, double mpp) {
  vertices_.clear();
  indices_.clear();
  Ranges r;
  auto kindIndex = [](VehicleKind kind) { return kind == VehicleKind::kAircraft ? 0 : 1; };
  r.ghosts.first = indices_.size();
  for (int k = 0; k < 2; ++k) {
    for (const SlotGhost& g : scene.slots) {
      if (kindIndex(g.kind) != k || !finitePose(g.x, g.y, g.theta)) continue;
      VehicleDraw sized;
      sized.length = g.length;
      appendFlat(meshes_[k], place(s, g.kind, g.x, g.y, g.theta, g.length, g.width, s.vehicleScale(sized, mpp)),
                 false, withAlpha(g.colour, 0.30f));
    }
  }
  r.ghosts.count = indices_.size() - r.ghosts.first;
  r.shadows.first = indices_.size();
  if (s.options.drawShadows) {
    for (int k = 0; k < 2; ++k) {
      for (const VehicleDraw& v : scene.vehicles) {
        if (kindIndex(v.kind) != k || !finitePose(v.x, v.y, v.theta)) continue;
        appendFlat(meshes_[k], place(s, v.kind, v.x, v.y, v.theta, v.length, v.width, s.vehicleScale(v, mpp)), true,
                   {0.10f, 0.11f, 0.12f, 0.26f});
      }
    }
  }
  r.shadows.count = indices_.size() - r.shadows.first;
  r.lit.first = indices_.size();
  for (int k = 0; k < 2; ++k) {
    for (const VehicleDraw& v : scene.vehicles) {
      if (kindIndex(v.kind) != k || !finitePose(v.x, v.y, v.theta)) continue;
      appendLit(meshes_[k], place(s, v.kind, v.x, v.y, v.theta, v.length, v.width, s.vehicleScale(v, mpp)), v.colour,
                v.inContact);
    }
  }
  r.lit.count = indices_.size() - r.lit.first;
  return r;
}

const std::vector<PixelBox>& VehicleGeometry::layerBoxes(const FrameSettings& s, const SceneSnapshot& scene,
                                                         const std::array<float, 16>& vp, double mpp) {
  layerBoxes_.clear();
  const int W = s.options.width, H = s.options.height;
  auto boxOf = [&](const std::vector<std::array<double, 3>>& points) {
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& p : points) {
      double clip[4];
      for (int r = 0; r < 4; ++r) clip[r] = vp[r] * p[0] + vp[4 + r] * p[1] + vp[8 + r] * p[2] + vp[12 + r];
      if (!(clip[3] > 1e-9)) {  // behind an oblique camera: take the whole image
        layerBoxes_.push_back({0, 0, W, H});
        return;
      }
      const double px = (clip[0] / clip[3] * 0.5 + 0.5) * W, py = (clip[1] / clip[3] * 0.5 + 0.5) * H;
      x0 = std::min(x0, px);
      y0 = std::min(y0, py);
      x1 = std::max(x1, px);
      y1 = std::max(y1, py);
    }
    // Clamp before converting: far-off or non-finite points must not overflow an int.
    auto px = [](double v, int hi) { return std::isfinite(v) ? std::clamp(v, -4.0, hi + 4.0) : -4.0; };
    const PixelBox b{std::max(0, static_cast<int>(std::floor(px(x0, W))) - 2),
                     std::max(0, static_cast<int>(std::floor(px(y0, H))) - 2),
                     std::min(W, static_cast<int>(std::ceil(px(x1, W))) + 2),
                     std::min(H, static_cast<int>(std::ceil(px(y1, H))) + 2)};
    if (b.x1 > b.x0 && b.y1 > b.y0) layerBoxes_.push_back(b);
  };
  auto addBox = [&](VehicleKind kind, double x, double y, double theta, double length, double width, double scale,
                    bool flat, bool shadow) {
    const MeshData& m = mesh(kind);
    const double hl = 0.5 * length * scale, hw = 0.5 * width * scale;
    const double z0 = flat ? 0.0 : (kind == VehicleKind::kAircraft ? s.options.aircraftAltitude * length * scale : 0.0);
    const double z1 = flat ? 0.0 : z0 + m.height * length * scale / m.length;
    const double c = std::cos(theta), sn = std::sin(theta);
    corners_.clear();
    for (double u : {-hl, hl})
      for (double v : {-hw, hw})
        for (double z : {z0, z1}) {
          const double wx = x + c * u - sn * v, wy = y + sn * u + c * v;
          corners_.push_back({wx, wy, z});
          if (shadow) corners_.push_back({wx - kLightDir[0] / kLightDir[2] * z, wy - kLightDir[1] / kLightDir[2] * z, 0.0});
        }
    boxOf(corners_);
  };
  for (const VehicleDraw& v : scene.vehicles) {
    if (!finitePose(v.x, v.y, v.theta)) continue;
    addBox(v.kind, v.x, v.y, v.theta, v.length, v.width, s.vehicleScale(v, mpp), false, s.options.drawShadows);
  }
  for (const SlotGhost& g : scene.slots) {
    if (!finitePose(g.x, g.y, g.theta)) continue;
    VehicleDraw sized;
    sized.length = g.length;
    addBox(g.kind, g.x, g.y, g.theta, g.length, g.width, s.vehicleScale(sized, mpp), true, false);
  }
  layerBoxes_ = disjointBoxes(layerBoxes_);
  return layerBoxes_;
}

}  // namespace formations::render::detail
