#pragma once
// Ground overlays: the leader path, trails, planned curves and the rings around the leader and
// vehicles in contact, as anti-aliased triangles on the ground plane.
#include <formations/render/scene.h>

#include "frame_settings.h"
#include "geometry_builders.h"
#include "gl_api.h"
#include "gl_program.h"

#include <array>

namespace formations::render::detail {

/// Builds the overlays of a frame on the CPU and draws them in one call.
class OverlayPass {
 public:
  /// Makes the program, vertex array and streams (context current).
  void create(const GlApi& gl);
  /// Deletes them (context current).
  void release(const GlApi& gl);

  /// This frame's overlays of `scene`; `mpp` is metres per final pixel.
  void build(const FrameSettings& s, const SceneSnapshot& scene, double mpp);
  /// Draws what build() made, seen through `vp`.
  void draw(const GlApi& gl, const std::array<float, 16>& vp);

 private:
  OverlayBuilder overlay_;
  GLuint program_ = 0;
  IndexedStreams streams_;
};

}  // namespace formations::render::detail
