#pragma once
// The supersampled mesh layer (AntiAliasing::kMeshSupersample): meshes, shadows and ghosts are
// drawn at 2×2 resolution into a layer, only inside the screen boxes they cover, and those
// boxes are box-filtered and composited over the frame. Also the texel-exact copy of the
// top-down ground into a multisampled frame, which draws with the same composite program.
#include "frame_settings.h"
#include "geometry_builders.h"
#include "gl_api.h"
#include "gl_program.h"

#include <vector>

namespace formations::render::detail {

/// The mesh layer's framebuffer and the composite that puts it in the frame.
class MeshLayer {
 public:
  /// Makes the programs, the box stream and (s.layered) the layer framebuffer, premultiplied
  /// RGBA at twice the final size (context current). Throws RenderError if it is incomplete.
  void create(const GlApi& gl, const FrameSettings& s);
  /// Deletes them (context current).
  void release(const GlApi& gl);

  /// Binds the layer and clears the `boxes` (final pixels, disjoint) with one draw: transparent
  /// colour, far depth, stencil 0. Leaves depth test off and blending on, as the frame has them.
  void begin(const GlApi& gl, const FrameSettings& s, const std::vector<PixelBox>& boxes);
  /// Blends the boxes of begin() from the layer over `drawFbo` (each pixel once).
  void composite(const GlApi& gl, const FrameSettings& s, GLuint drawFbo);
  /// MSAA: `texture` (framebuffer size) replaces every sample of the bound multisampled frame.
  void copyIntoMultisampled(const GlApi& gl, const FrameSettings& s, GLuint texture);

 private:
  GLuint fbo_ = 0, colour_ = 0, depth_ = 0;
  GLuint compositeProgram_ = 0, clearProgram_ = 0, vao_ = 0;
  Stream vertices_;
  std::vector<float> scratch_;  // two triangles per box, pixel coordinates
};

}  // namespace formations::render::detail
