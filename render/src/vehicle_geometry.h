#pragma once
// The vehicles of a frame as one CPU vertex stream: slot ghosts and planar shadows (the convex
// hulls of each mesh part flattened onto the ground) and the lit meshes, placed and scaled in
// world coordinates; and the screen boxes the supersampled mesh layer must hold.
#include <formations/render/scene.h>

#include "frame_settings.h"
#include "geometry_builders.h"
#include "mesh.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace formations::render::detail {

/// The vehicle meshes and the per-frame geometry built from them.
class VehicleGeometry {
 public:
  /// Floats per vertex: world position (3, m), normal (3, world frame, not normalised), colour
  /// with opacity (4), emissive red (1).
  static constexpr int kFloatsPerVertex = 11;
  /// A run of indices in indices().
  struct IndexRange {
    std::size_t first = 0, count = 0;
  };
  /// The passes of a frame, aircraft before cars in each.
  struct Ranges {
    IndexRange ghosts, shadows, lit;
  };

  /// Loads aircraft.obj and car.obj from `meshDir`; throws RenderError naming a missing file.
  explicit VehicleGeometry(const std::string& meshDir);

  /// This frame's vehicle geometry of `scene` into vertices() and indices(); `mpp` is metres per
  /// final pixel.
  Ranges build(const FrameSettings& s, const SceneSnapshot& scene, double mpp);
  /// Screen boxes (final pixels, GL orientation, disjoint) of everything the mesh layer will
  /// hold: vehicles with their shadows, and slot ghosts, seen through `vp`.
  const std::vector<PixelBox>& layerBoxes(const FrameSettings& s, const SceneSnapshot& scene,
                                          const std::array<float, 16>& vp, double mpp);
  /// The height of the top of `v` as drawn at `scale`, m (aircraft fly above their ground point).
  double drawnTop(const FrameSettings& s, const VehicleDraw& v, double scale) const;

  const std::vector<float>& vertices() const { return vertices_; }
  const std::vector<std::uint32_t>& indices() const { return indices_; }

 private:
  // Where mesh coordinates go: (x, y, z) ↦ (px + c·sx·x − s·sy·y, py + s·sx·x + c·sy·y, pz + sx·z).
  struct Placement {
    double px, py, pz, c, s, sx, sy;
  };
  const MeshData& mesh(VehicleKind kind) const { return meshes_[kind == VehicleKind::kAircraft ? 0 : 1]; }
  Placement place(const FrameSettings& s, VehicleKind kind, double x, double y, double theta, double length,
                  double width, double scale) const;
  void appendFlat(const MeshData& mesh, const Placement& p, bool alongLight, const Rgba& colour);
  void appendLit(const MeshData& mesh, const Placement& p, const Rgb& colour, bool contact);

  MeshData meshes_[2];  // aircraft, car
  std::vector<float> vertices_;
  std::vector<std::uint32_t> indices_;
  std::vector<Point2> hullInput_, hull_, hulls_;  // hulls_: this vehicle's drawn hulls, back to back
  std::vector<std::size_t> hullStarts_;
  std::vector<PixelBox> layerBoxes_;
  std::vector<std::array<double, 3>> corners_;
};

}  // namespace formations::render::detail
