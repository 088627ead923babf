#include "overlay_pass.h"

#include "shaders.h"

#include <algorithm>

namespace formations::render::detail {

void OverlayPass::create(const GlApi& gl) {
  program_ = linkProgram(gl, kOverlayVertex, kOverlayFragment, "overlay");
  streams_.create(gl, {3, 4, 2});  // position, colour, fade
  static_assert(OverlayBuilder::kFloatsPerVertex == 3 + 4 + 2);
}

void OverlayPass::release(const GlApi& gl) {
  streams_.release(gl);
  gl.DeleteProgram(program_);
}

void OverlayPass::build(const FrameSettings& s, const SceneSnapshot& scene, double mpp) {
  overlay_.clear();
  overlay_.setFeather(mpp / s.ss);  // one framebuffer pixel
  const double px = mpp * s.ui;  // one layout pixel on the ground, m
  const double minStep = 0.25 * mpp;  // simplification tolerance: a quarter pixel
  if (scene.leaderPath.points.size() > 1) {
    overlay_.ribbon(decimate(scene.leaderPath.points, minStep), 3.5 * px, scene.leaderPath.colour, 0.13f, 0.13f);
  }
  for (const Polyline& trail : scene.trails) {
    overlay_.ribbon(decimate(trail.points, minStep), 1.1 * px, trail.colour, 0.05f, 0.80f);
  }
  for (const Polyline& curve : scene.plannedCurves) {
    overlay_.dashed(decimate(curve.points, minStep), 1.1 * px, withAlpha(curve.colour, 0.95f), 7.0 * px, 5.0 * px);
  }
  for (const VehicleDraw& v : scene.vehicles) {
    if (!finitePose(v.x, v.y, v.theta)) continue;
    const double r = 0.62 * std::max(v.length, v.width) * s.vehicleScale(v, mpp) + 3.0 * px;
    if (v.leader) {
      const Rgb gold{0.98f, 0.74f, 0.10f};
      overlay_.disc(v.x, v.y, r, withAlpha(gold, 0.10f), withAlpha(gold, 0.22f));
      overlay_.ring(v.x, v.y, r, 1.25 * px, withAlpha(gold, 0.95f));
    }
    if (v.inContact) {
      const Rgb red = contactColour();
      const double rc = r + (v.leader ? 4.0 * px : 0.0);
      overlay_.disc(v.x, v.y, rc, withAlpha(red, 0.18f), withAlpha(red, 0.30f));
      overlay_.ring(v.x, v.y, rc, 1.6 * px, withAlpha(red, 1.0f));
    }
  }
}

void OverlayPass::draw(const GlApi& gl, const std::array<float, 16>& vp) {
  if (overlay_.indexCount() == 0) return;
  gl.UseProgram(program_);
  gl.UniformMatrix4fv(uniform(gl, program_, "uViewProj"), 1, GL_FALSE, vp.data());
  gl.BindVertexArray(streams_.vao);
  refill(gl, GL_ARRAY_BUFFER, streams_.vertices, overlay_.vertices().data(), overlay_.vertices().size() * sizeof(float));
  refill(gl, GL_ELEMENT_ARRAY_BUFFER, streams_.indices, overlay_.indices().data(),
         overlay_.indices().size() * sizeof(std::uint32_t));
  gl.DrawElements(GL_TRIANGLES, overlay_.indexCount(), GL_UNSIGNED_INT, nullptr);
}

}  // namespace formations::render::detail
