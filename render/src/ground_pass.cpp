#include "ground_pass.h"

#include "gl_program.h"
#include "shaders.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace formations::render::detail {

void GroundPass::create(const GlApi& gl) {
  program_ = linkProgram(gl, kGroundVertex, kGroundFragment, "ground");
  // One quad, scaled and placed by uniforms.
  const float corners[] = {-1, -1, 1, -1, -1, 1, 1, 1};
  gl.GenVertexArrays(1, &vao_);
  gl.GenBuffers(1, &vbo_);
  gl.BindVertexArray(vao_);
  gl.BindBuffer(GL_ARRAY_BUFFER, vbo_);
  gl.BufferData(GL_ARRAY_BUFFER, sizeof corners, corners, GL_STATIC_DRAW);
  floatAttributes(gl, {2});
  gl.BindVertexArray(0);
}

void GroundPass::release(const GlApi& gl) {
  gl.DeleteBuffers(1, &vbo_);
  gl.DeleteVertexArrays(1, &vao_);
  gl.DeleteProgram(program_);
}

void GroundPass::drawOblique(const GlApi& gl, const FrameSettings& s, const CameraView& view,
                             const std::array<float, 16>& vp) const {
  const RendererOptions& options = s.options;
  const double spacing = s.gridSpacing(view);
  const double major = 5.0 * spacing;
  // Grid coordinates relative to a major-line origin near the centre keep float precision.
  const double ox = std::round(view.centerX / major) * major, oy = std::round(view.centerY / major) * major;
  const double halfSize = 60.0 * view.halfHeight;  // reaches past the fog's far end
  gl.UseProgram(program_);
  gl.UniformMatrix4fv(uniform(gl, program_, "uViewProj"), 1, GL_FALSE, vp.data());
  gl.Uniform2f(uniform(gl, program_, "uOrigin"), static_cast<float>(ox), static_cast<float>(oy));
  gl.Uniform1f(uniform(gl, program_, "uHalfSize"), static_cast<float>(halfSize));
  gl.Uniform1f(uniform(gl, program_, "uSpacing"), static_cast<float>(spacing));
  const Rgb& g = options.ground;
  const Rgb& mi = options.gridMinor;
  const Rgb& ma = options.gridMajor;
  const Rgb& sky = options.sky;
  gl.Uniform3f(uniform(gl, program_, "uGround"), g.r, g.g, g.b);
  gl.Uniform3f(uniform(gl, program_, "uMinor"), mi.r, mi.g, mi.b);
  gl.Uniform3f(uniform(gl, program_, "uMajor"), ma.r, ma.g, ma.b);
  gl.Uniform3f(uniform(gl, program_, "uSky"), sky.r, sky.g, sky.b);
  gl.Uniform1f(uniform(gl, program_, "uMinorWidth"), static_cast<float>(1.0 * s.ui * s.ss));
  gl.Uniform1f(uniform(gl, program_, "uMajorWidth"), static_cast<float>(1.6 * s.ui * s.ss));
  gl.Uniform2f(uniform(gl, program_, "uFogCentre"), static_cast<float>(view.centerX - ox),
               static_cast<float>(view.centerY - oy));
  gl.Uniform2f(uniform(gl, program_, "uFog"), static_cast<float>(5.0 * view.halfHeight),
               static_cast<float>(40.0 * view.halfHeight));
  gl.BindVertexArray(vao_);
  gl.DrawArrays(GL_TRIANGLE_STRIP, 0, 4);
}

// Pixel i spans [i, i + 1], world coordinate w sits at pixel (w - origin) / fbMpp. A line of
// half width hw pixels covers pixel i by clamp(hw + 0.5 - |i + 0.5 - centre|, 0, 1): its exact
// box-filtered area for hw >= 0.5 (lines are at least one final pixel wide).
void GroundPass::gridCoverage(const FrameSettings& s, double origin, double fbMpp, int n, double spacing,
                              std::vector<float>& cover, std::vector<char>& major) {
  cover.assign(static_cast<std::size_t>(n), 0.0f);
  major.assign(static_cast<std::size_t>(n), 0);
  const double hwMinor = 0.5 * std::max(1.0, s.ui) * s.ss, hwMajor = 0.5 * std::max(1.0, 1.6 * s.ui) * s.ss;
  const double reach = hwMajor + 1.0;
  const auto k0 = static_cast<long long>(std::floor((origin - reach * fbMpp) / spacing));
  const auto k1 = static_cast<long long>(std::ceil((origin + (n + reach) * fbMpp) / spacing));
  for (long long k = k0; k <= k1; ++k) {
    const bool isMajor = k % 5 == 0;
    const double hw = isMajor ? hwMajor : hwMinor;
    const double centre = (static_cast<double>(k) * spacing - origin) / fbMpp;
    const int i0 = std::max(0, static_cast<int>(std::floor(centre - hw - 0.5)));
    const int i1 = std::min(n - 1, static_cast<int>(std::ceil(centre + hw + 0.5)));
    for (int i = i0; i <= i1; ++i) {
      const double c = std::clamp(hw + 0.5 - std::abs(i + 0.5 - centre), 0.0, 1.0);
      if (c <= 0.0) continue;
      cover[static_cast<std::size_t>(i)] = static_cast<float>(c);
      major[static_cast<std::size_t>(i)] = isMajor ? 1 : 0;
    }
  }
}

// The same picture as drawing each line as an anti-aliased strip blended over the ground (minor
// vertical, minor horizontal, major vertical, major horizontal), but the CPU writes each pixel
// once: under llvmpipe thin screen-long strips cost milliseconds (every strip triangle shades
// every 4×4 block it touches).
void GroundPass::uploadTopDown(const GlApi& gl, const FrameSettings& s, const CameraView& view, double mpp,
                               GLuint texture) {
  const RendererOptions& options = s.options;
  const double spacing = s.gridSpacing(view);
  const std::array<double, 4> key{view.centerX, view.centerY, view.halfHeight, spacing};
  const auto W = static_cast<std::size_t>(s.fbWidth), H = static_cast<std::size_t>(s.fbHeight);
  if (!valid_ || key != key_) {
    const double fbMpp = mpp / s.ss;
    const double left = view.centerX - 0.5 * s.fbWidth * fbMpp, bottom = view.centerY - 0.5 * s.fbHeight * fbMpp;
    const double linesX = view.halfHeight * 2.0 * options.width / options.height / spacing;
    const bool drawGrid = linesX <= 4000.0 && 2.0 * view.halfHeight / spacing <= 4000.0;
    if (drawGrid) {
      gridCoverage(s, left, fbMpp, s.fbWidth, spacing, columnCover_, columnMajor_);
      gridCoverage(s, bottom, fbMpp, s.fbHeight, spacing, rowCover_, rowMajor_);
    } else {  // a spacing this fine is invisible anyway
      columnCover_.assign(W, 0.0f);
      rowCover_.assign(H, 0.0f);
      columnMajor_.assign(W, 0);
      rowMajor_.assign(H, 0);
    }
    const Rgb& g = options.ground;
    const Rgb& mi = options.gridMinor;
    const Rgb& ma = options.gridMajor;
    // One pixel: the ground, then blended over it minor vertical, minor horizontal, major
    // vertical and major horizontal line coverage (the order strips would be drawn in).
    auto shade = [&](float cx, bool mx, float cy, bool my) {
      const float ground[3] = {g.r, g.g, g.b}, minor[3] = {mi.r, mi.g, mi.b}, majorC[3] = {ma.r, ma.g, ma.b};
      std::uint8_t bytes[4] = {0, 0, 0, 255};
      for (int j = 0; j < 3; ++j) {
        float c = ground[j];
        if (!mx) c += (minor[j] - c) * cx;
        if (!my) c += (minor[j] - c) * cy;
        if (mx) c += (majorC[j] - c) * cx;
        if (my) c += (majorC[j] - c) * cy;
        bytes[j] = static_cast<std::uint8_t>(std::clamp(c, 0.0f, 1.0f) * 255.0f + 0.5f);
      }
      std::uint32_t rgba = 0;
      std::memcpy(&rgba, bytes, 4);
      return rgba;
    };
    lineColumns_.clear();
    for (std::size_t x = 0; x < W; ++x)
      if (columnCover_[x] > 0.0f) lineColumns_.push_back(x);
    image_.resize(W * H);
    std::uint32_t* plain = nullptr;  // rows without a horizontal line are all the same
    for (std::size_t y = 0; y < H; ++y) {
      std::uint32_t* row = image_.data() + y * W;
      if (rowCover_[y] == 0.0f && plain != nullptr) {
        std::memcpy(row, plain, W * sizeof(std::uint32_t));
        continue;
      }
      std::fill(row, row + W, shade(0.0f, false, rowCover_[y], rowMajor_[y] != 0));
      for (std::size_t x : lineColumns_) row[x] = shade(columnCover_[x], columnMajor_[x] != 0, rowCover_[y], rowMajor_[y] != 0);
      if (rowCover_[y] == 0.0f) plain = row;
    }
    key_ = key;
    valid_ = true;
  }
  gl.BindTexture(GL_TEXTURE_2D, texture);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, s.fbWidth, s.fbHeight, GL_RGBA, GL_UNSIGNED_BYTE, image_.data());
}

}  // namespace formations::render::detail
