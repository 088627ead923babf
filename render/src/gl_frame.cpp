#include "gl_frame.h"

#include <formations/render/error.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace formations::render::detail {

namespace {
constexpr GLenum kPackInvertMesa = 0x8758;  // GL_PACK_INVERT_MESA (GL_MESA_pack_invert)
}  // namespace

void GlFrame::create(FrameSettings& s) {
  gl_.load(*context_);
  rendererName_ = reinterpret_cast<const char*>(gl_.GetString(GL_RENDERER));
  GLint extensions = 0;
  gl_.GetIntegerv(GL_NUM_EXTENSIONS, &extensions);
  for (GLint i = 0; i < extensions; ++i) {
    const auto* name = reinterpret_cast<const char*>(gl_.GetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
    if (name != nullptr && std::strcmp(name, "GL_MESA_pack_invert") == 0) packInvert_ = true;
  }
  GLint maxSamples = 0;
  gl_.GetIntegerv(GL_MAX_SAMPLES, &maxSamples);
  if (s.options.antiAliasing == AntiAliasing::kMsaa) {
    s.samples = std::min(std::max(s.options.samples, 2), static_cast<int>(maxSamples));
    if (s.samples < 2) {
      s.samples = 0;
      s.ss = 2;  // no multisampling in this driver: supersample instead
    }
  } else if (s.options.antiAliasing == AntiAliasing::kSupersample) {
    s.ss = 2;
  } else if (s.options.antiAliasing == AntiAliasing::kMeshSupersample) {
    s.layered = true;
  }
  s.fbWidth = s.options.width * s.ss;
  s.fbHeight = s.options.height * s.ss;

  const GlApi& gl = gl_;
  gl.GenFramebuffers(1, &drawFbo_);
  gl.GenRenderbuffers(1, &drawColour_);
  gl.GenRenderbuffers(1, &drawDepth_);
  gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo_);
  gl.GenTextures(1, &drawTexture_);
  gl.BindTexture(GL_TEXTURE_2D, drawTexture_);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, s.fbWidth, s.fbHeight, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  if (s.samples > 0) {
    gl.BindRenderbuffer(GL_RENDERBUFFER, drawColour_);
    gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, s.samples, GL_RGBA8, s.fbWidth, s.fbHeight);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, drawColour_);
  } else {
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, drawTexture_, 0);
  }
  gl.BindRenderbuffer(GL_RENDERBUFFER, drawDepth_);
  if (s.samples > 0) {
    gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, s.samples, GL_DEPTH24_STENCIL8, s.fbWidth, s.fbHeight);
  } else {
    gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, s.fbWidth, s.fbHeight);
  }
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, drawDepth_);
  if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw RenderError("OpenGL: the drawing framebuffer (" + std::to_string(s.fbWidth) + "×" +
                      std::to_string(s.fbHeight) + ", " + std::to_string(s.samples) + " samples) is incomplete");
  }
  if (s.samples > 0 || s.ss > 1) {
    gl.GenFramebuffers(1, &resolveFbo_);
    gl.GenRenderbuffers(1, &resolveColour_);
    gl.BindFramebuffer(GL_FRAMEBUFFER, resolveFbo_);
    gl.BindRenderbuffer(GL_RENDERBUFFER, resolveColour_);
    gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, s.options.width, s.options.height);
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolveColour_);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw RenderError("OpenGL: the resolve framebuffer is incomplete");
    }
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
}

void GlFrame::release() {
  const GLuint textures[] = {drawTexture_};
  gl_.DeleteTextures(1, textures);
  const GLuint fbos[] = {drawFbo_, resolveFbo_};
  gl_.DeleteFramebuffers(2, fbos);
  const GLuint rbs[] = {drawColour_, drawDepth_, resolveColour_};
  gl_.DeleteRenderbuffers(3, rbs);
}

void GlFrame::checkError(const char* step) const {
  const GLenum e = gl_.GetError();
  if (e != GL_NO_ERROR) {
    char buffer[96];
    std::snprintf(buffer, sizeof buffer, "OpenGL error 0x%04x during %s", e, step);
    throw RenderError(std::string(buffer) + " (" + context_->description() + ")");
  }
}

void GlFrame::bindDraw(const FrameSettings& s) const {
  gl_.BindFramebuffer(GL_FRAMEBUFFER, drawFbo_);
  gl_.Viewport(0, 0, s.fbWidth, s.fbHeight);
}

void GlFrame::readInto(const FrameSettings& s, Image& out) {
  const GlApi& gl = gl_;
  const int width = s.options.width, height = s.options.height;
  GLuint readFbo = drawFbo_;
  if (resolveFbo_ != 0) {
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, drawFbo_);
    gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, resolveFbo_);
    gl.BlitFramebuffer(0, 0, s.fbWidth, s.fbHeight, 0, 0, width, height, GL_COLOR_BUFFER_BIT,
                       s.ss > 1 ? GL_LINEAR : GL_NEAREST);
    readFbo = resolveFbo_;
  }
  gl.BindFramebuffer(GL_READ_FRAMEBUFFER, readFbo);
  gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  out.resize(width, height);
  // GL rows run bottom-up; images run top-down. RGBA bytes from an RGBA8 buffer are
  // llvmpipe's plain-copy path; Mesa's pack-invert flips rows while copying them.
  if (packInvert_) {
    gl.PixelStorei(kPackInvertMesa, GL_TRUE);
    gl.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
    gl.PixelStorei(kPackInvertMesa, GL_FALSE);
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    checkError("rendering a frame");
    return;
  }
  const std::size_t rowBytes = static_cast<std::size_t>(width) * 4u;
  readback_.resize(rowBytes * static_cast<std::size_t>(height));
  gl.ReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, readback_.data());
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  checkError("rendering a frame");
  for (int y = 0; y < height; ++y) {
    std::memcpy(out.rgba.data() + static_cast<std::size_t>(y) * rowBytes,
                readback_.data() + static_cast<std::size_t>(height - 1 - y) * rowBytes, rowBytes);
  }
}

}  // namespace formations::render::detail
