#include "vehicle_pass.h"

#include "shaders.h"

namespace formations::render::detail {

namespace {

void drawRange(const GlApi& gl, const VehicleGeometry::IndexRange& r) {
  gl.DrawElements(GL_TRIANGLES, static_cast<GLsizei>(r.count), GL_UNSIGNED_INT,
                  reinterpret_cast<const void*>(r.first * sizeof(std::uint32_t)));
}

}  // namespace

void VehiclePass::create(const GlApi& gl) {
  program_ = linkProgram(gl, kMeshVertex, kMeshFragment, "mesh");
  streams_.create(gl, {3, 3, 4, 1});  // position, normal, colour, emissive
  static_assert(VehicleGeometry::kFloatsPerVertex == 3 + 3 + 4 + 1);
}

void VehiclePass::release(const GlApi& gl) {
  streams_.release(gl);
  gl.DeleteProgram(program_);
}

void VehiclePass::draw(const GlApi& gl, const FrameSettings& s, VehicleGeometry& geometry, MeshLayer& layer,
                       GLuint drawFbo, const SceneSnapshot& scene, const CameraView& view,
                       const std::array<float, 16>& vp, double mpp) {
  if (scene.vehicles.empty() && scene.slots.empty()) return;
  const VehicleGeometry::Ranges r = geometry.build(s, scene, mpp);
  if (s.layered) {
    const std::vector<PixelBox>& boxes = geometry.layerBoxes(s, scene, vp, mpp);
    if (boxes.empty()) return;
    layer.begin(gl, s, boxes);
  }

  gl.UseProgram(program_);
  gl.BindVertexArray(streams_.vao);
  refill(gl, GL_ARRAY_BUFFER, streams_.vertices, geometry.vertices().data(), geometry.vertices().size() * sizeof(float));
  refill(gl, GL_ELEMENT_ARRAY_BUFFER, streams_.indices, geometry.indices().data(),
         geometry.indices().size() * sizeof(std::uint32_t));
  gl.UniformMatrix4fv(uniform(gl, program_, "uViewProj"), 1, GL_FALSE, vp.data());
  gl.Uniform3f(uniform(gl, program_, "uLightDir"), static_cast<float>(kLightDir[0]), static_cast<float>(kLightDir[1]),
               static_cast<float>(kLightDir[2]));
  const auto eye = view.eye();
  gl.Uniform3f(uniform(gl, program_, "uEye"), static_cast<float>(eye[0]), static_cast<float>(eye[1]),
               static_cast<float>(eye[2]));
  const GLint uPass = uniform(gl, program_, "uPass");

  // Flattened passes on the ground. A stencil bit per pass lets each pixel be blended once,
  // however many faces of a silhouette overlap there. (Blending straight-alpha colours onto
  // the cleared layer leaves premultiplied colour in it, as the composite expects.)
  // Meshes are closed with outward (counter-clockwise) faces, and every camera looks down on
  // the ground. So the lit pass needs only the faces towards the camera, and the shadow pass
  // only the faces towards the light: those project onto the ground counter-clockwise seen
  // from above and cover the whole shadow. Culling the rest halves llvmpipe's triangle work.
  gl.Enable(GL_CULL_FACE);
  gl.CullFace(GL_BACK);
  gl.Enable(GL_STENCIL_TEST);
  gl.StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
  gl.Uniform1i(uPass, 1);  // slot ghosts: each follower's silhouette, translucent
  gl.StencilMask(0x01);
  gl.StencilFunc(GL_NOTEQUAL, 0x01, 0x01);
  if (r.ghosts.count > 0) drawRange(gl, r.ghosts);
  if (r.shadows.count > 0) {
    gl.StencilMask(0x02);  // planar shadows along the key light (their colour is in the vertices)
    gl.StencilFunc(GL_NOTEQUAL, 0x02, 0x02);
    drawRange(gl, r.shadows);
  }
  gl.StencilMask(0xFF);  // glClear honours the mask: the next frame must clear every bit
  gl.Disable(GL_STENCIL_TEST);

  gl.Uniform1i(uPass, 0);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_LESS);
  gl.DepthMask(GL_TRUE);
  gl.Disable(GL_BLEND);
  if (r.lit.count > 0) drawRange(gl, r.lit);
  gl.Disable(GL_DEPTH_TEST);
  gl.DepthMask(GL_FALSE);
  gl.Disable(GL_CULL_FACE);
  gl.Enable(GL_BLEND);
  if (s.layered) layer.composite(gl, s, drawFbo);
}

}  // namespace formations::render::detail
