#include "mesh_layer.h"

#include <formations/render/error.h>

#include "shaders.h"

namespace formations::render::detail {

void MeshLayer::create(const GlApi& gl, const FrameSettings& s) {
  compositeProgram_ = linkProgram(gl, kCompositeVertex, kCompositeFragment, "composite");
  clearProgram_ = linkProgram(gl, kLayerClearVertex, kLayerClearFragment, "layer clear");
  gl.GenVertexArrays(1, &vao_);
  gl.GenBuffers(1, &vertices_.buffer);
  gl.BindVertexArray(vao_);
  gl.BindBuffer(GL_ARRAY_BUFFER, vertices_.buffer);
  floatAttributes(gl, {2});
  gl.BindVertexArray(0);
  if (!s.layered) return;
  const int w = 2 * s.options.width, h = 2 * s.options.height;
  gl.GenFramebuffers(1, &fbo_);
  gl.GenTextures(1, &colour_);
  gl.GenRenderbuffers(1, &depth_);
  gl.BindTexture(GL_TEXTURE_2D, colour_);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_, 0);
  gl.BindRenderbuffer(GL_RENDERBUFFER, depth_);
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, w, h);
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, depth_);
  if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw RenderError("OpenGL: the supersampled mesh layer framebuffer is incomplete");
  }
  // Nothing is composited where nothing was drawn, but start from a clear layer anyway.
  gl.ClearColor(0.0f, 0.0f, 0.0f, 0.0f);
  gl.Clear(GL_COLOR_BUFFER_BIT);
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
}

void MeshLayer::release(const GlApi& gl) {
  gl.DeleteBuffers(1, &vertices_.buffer);
  gl.DeleteVertexArrays(1, &vao_);
  gl.DeleteProgram(compositeProgram_);
  gl.DeleteProgram(clearProgram_);
  gl.DeleteTextures(1, &colour_);
  gl.DeleteFramebuffers(1, &fbo_);
  gl.DeleteRenderbuffers(1, &depth_);
}

void MeshLayer::begin(const GlApi& gl, const FrameSettings& s, const std::vector<PixelBox>& boxes) {
  scratch_.clear();
  for (const PixelBox& b : boxes) {
    const auto x0 = static_cast<float>(b.x0), y0 = static_cast<float>(b.y0);
    const auto x1 = static_cast<float>(b.x1), y1 = static_cast<float>(b.y1);
    scratch_.insert(scratch_.end(), {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1});
  }
  gl.BindVertexArray(vao_);
  refill(gl, GL_ARRAY_BUFFER, vertices_, scratch_.data(), scratch_.size() * sizeof(float));
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo_);
  gl.Viewport(0, 0, 2 * s.options.width, 2 * s.options.height);
  // One draw over the boxes: a scissored glClear per box costs far more under llvmpipe.
  gl.UseProgram(clearProgram_);
  gl.Uniform2f(uniform(gl, clearProgram_, "uSize"), static_cast<float>(s.options.width),
               static_cast<float>(s.options.height));
  gl.Disable(GL_BLEND);
  gl.Enable(GL_DEPTH_TEST);
  gl.DepthFunc(GL_ALWAYS);
  gl.DepthMask(GL_TRUE);
  gl.Enable(GL_STENCIL_TEST);
  gl.StencilMask(0xFF);
  gl.StencilFunc(GL_ALWAYS, 0, 0xFF);
  gl.StencilOp(GL_REPLACE, GL_REPLACE, GL_REPLACE);
  gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(scratch_.size() / 2));
  gl.Disable(GL_STENCIL_TEST);
  gl.Disable(GL_DEPTH_TEST);
  gl.DepthMask(GL_FALSE);
  gl.Enable(GL_BLEND);
}

// The box vertices are still in vertices_ from begin().
void MeshLayer::composite(const GlApi& gl, const FrameSettings& s, GLuint drawFbo) {
  gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo);
  gl.Viewport(0, 0, s.fbWidth, s.fbHeight);
  gl.UseProgram(compositeProgram_);
  gl.Uniform2f(uniform(gl, compositeProgram_, "uSize"), static_cast<float>(s.options.width),
               static_cast<float>(s.options.height));
  gl.Uniform1i(uniform(gl, compositeProgram_, "uLayer"), 0);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, colour_);
  gl.BindVertexArray(vao_);
  gl.BlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(scratch_.size() / 2));
  gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
}

void MeshLayer::copyIntoMultisampled(const GlApi& gl, const FrameSettings& s, GLuint texture) {
  const auto w = static_cast<float>(s.fbWidth), h = static_cast<float>(s.fbHeight);
  scratch_.assign({0.0f, 0.0f, w, 0.0f, w, h, 0.0f, 0.0f, w, h, 0.0f, h});
  gl.UseProgram(compositeProgram_);
  gl.Uniform2f(uniform(gl, compositeProgram_, "uSize"), w, h);
  gl.Uniform1i(uniform(gl, compositeProgram_, "uLayer"), 0);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, texture);
  gl.BindVertexArray(vao_);
  refill(gl, GL_ARRAY_BUFFER, vertices_, scratch_.data(), scratch_.size() * sizeof(float));
  gl.Disable(GL_BLEND);
  gl.DrawArrays(GL_TRIANGLES, 0, 6);
  gl.Enable(GL_BLEND);
}

}  // namespace formations::render::detail
