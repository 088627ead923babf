#pragma once
// The ground: for oblique views a shaded quad with the metric grid and fog; for top-down views
// an image of the ground and grid drawn on the CPU, uploaded into the drawing texture.
#include <formations/render/camera.h>

#include "frame_settings.h"
#include "gl_api.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace formations::render::detail {

/// The ground and its grid.
class GroundPass {
 public:
  /// Makes the program and the quad (context current).
  void create(const GlApi& gl);
  /// Deletes them (context current).
  void release(const GlApi& gl);

  /// Oblique views: the ground quad with grid and fog, seen through `vp`.
  void drawOblique(const GlApi& gl, const FrameSettings& s, const CameraView& view,
                   const std::array<float, 16>& vp) const;
  /// Top-down views: the ground with its grid into `texture` (framebuffer size), rebuilt on the
  /// CPU only when the view or the grid spacing changed. `mpp` is metres per final pixel.
  void uploadTopDown(const GlApi& gl, const FrameSettings& s, const CameraView& view, double mpp, GLuint texture);

 private:
  // Coverage of the grid lines of one axis over `n` framebuffer pixels (every 5th line major).
  static void gridCoverage(const FrameSettings& s, double origin, double fbMpp, int n, double spacing,
                           std::vector<float>& cover, std::vector<char>& major);

  GLuint program_ = 0, vao_ = 0, vbo_ = 0;
  // The top-down image: RGBA bytes in memory order, GL row order, and what it was drawn for.
  std::vector<std::uint32_t> image_;
  std::array<double, 4> key_{};
  bool valid_ = false;
  std::vector<float> columnCover_, rowCover_;
  std::vector<char> columnMajor_, rowMajor_;
  std::vector<std::size_t> lineColumns_;
};

}  // namespace formations::render::detail
