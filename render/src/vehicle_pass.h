#pragma once
// Draws the vehicle stream of VehicleGeometry: slot ghosts and shadows blended once per pixel
// through the stencil, then the lit meshes with depth; through the mesh layer when the frame
// smooths meshes by supersampling them.
#include <formations/render/camera.h>
#include <formations/render/scene.h>

#include "frame_settings.h"
#include "gl_api.h"
#include "gl_program.h"
#include "mesh_layer.h"
#include "vehicle_geometry.h"

#include <array>

namespace formations::render::detail {

/// The mesh program and its streams.
class VehiclePass {
 public:
  /// Makes the program, vertex array and streams (context current).
  void create(const GlApi& gl);
  /// Deletes them (context current).
  void release(const GlApi& gl);

  /// Builds `scene`'s vehicles in `geometry` and draws them seen from `view` through `vp` into
  /// `drawFbo`, via `layer` when s.layered; `mpp` is metres per final pixel.
  void draw(const GlApi& gl, const FrameSettings& s, VehicleGeometry& geometry, MeshLayer& layer, GLuint drawFbo,
            const SceneSnapshot& scene, const CameraView& view, const std::array<float, 16>& vp, double mpp);

 private:
  GLuint program_ = 0;
  IndexedStreams streams_;
};

}  // namespace formations::render::detail
