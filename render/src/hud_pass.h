#pragma once
// Text and HUD: vehicle labels, the text panel (title, time, formation, error, contacts, extra
// lines) and the metric scale bar, as pixel quads over a font atlas texture.
#include <formations/render/camera.h>
#include <formations/render/scene.h>

#include "font_atlas.h"
#include "frame_settings.h"
#include "geometry_builders.h"
#include "gl_api.h"
#include "gl_program.h"
#include "vehicle_geometry.h"

#include <memory>

namespace formations::render::detail {

/// The HUD of a frame, built on the CPU and drawn in one call.
class HudPass {
 public:
  /// Rasterises the font at s.options.fontPath (body, title and small sizes at the frame's
  /// scale; throws RenderError naming the file), then makes the program, vertex array, stream
  /// and atlas texture (context current).
  void create(const GlApi& gl, const FrameSettings& s);
  /// Deletes them (context current).
  void release(const GlApi& gl);

  /// This frame's HUD for `scene` seen from `view`; labels sit above the vehicles as `vehicles`
  /// draws them. `mpp` is metres per final pixel.
  void build(const FrameSettings& s, const VehicleGeometry& vehicles, const SceneSnapshot& scene,
             const CameraView& view, double mpp);
  /// Draws what build() made.
  void draw(const GlApi& gl, const FrameSettings& s);

 private:
  std::unique_ptr<FontAtlas> font_;
  std::unique_ptr<HudBuilder> hud_;
  GLuint program_ = 0, vao_ = 0, atlas_ = 0;
  Stream vertices_;
};

}  // namespace formations::render::detail
