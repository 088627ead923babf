#pragma once
// The GL frame pipeline: the context, the entry points, the drawing framebuffer (single- or
// multisampled, or supersampled), its resolve and the readback into an Image.
#include <formations/render/gl_context.h>
#include <formations/render/image.h>

#include "frame_settings.h"
#include "gl_api.h"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace formations::render::detail {

/// Owns the context and the framebuffers every pass draws into.
class GlFrame {
 public:
  /// Makes the context current for the lifetime of the scope.
  class Scope {
   public:
    explicit Scope(GlContext& context) : context_(context) { context_.makeCurrent(); }
    ~Scope() { context_.releaseCurrent(); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    GlContext& context_;
  };

  /// Takes `context` (not null).
  explicit GlFrame(std::unique_ptr<GlContext> context) : context_(std::move(context)) {}
  GlFrame(const GlFrame&) = delete;
  GlFrame& operator=(const GlFrame&) = delete;

  /// With the context current: loads the entry points, reads what the driver offers, settles
  /// `s.samples`, `s.ss`, `s.layered` and the framebuffer size from `s.options.antiAliasing`,
  /// and makes the framebuffers. Throws RenderError naming what failed.
  void create(FrameSettings& s);
  /// Deletes the framebuffers (context current).
  void release();

  GlContext& context() { return *context_; }
  const GlContext& context() const { return *context_; }
  const GlApi& gl() const { return gl_; }
  /// The GL_RENDERER string.
  const std::string& rendererName() const { return rendererName_; }
  /// The framebuffer every pass draws into (framebuffer size).
  GLuint drawFbo() const { return drawFbo_; }
  /// The top-down ground image: the single-sampled drawing colour buffer itself, or (MSAA) a
  /// texture copied into the multisampled one.
  GLuint drawTexture() const { return drawTexture_; }

  /// Throws RenderError if GL reports an error, naming `step` and the context.
  void checkError(const char* step) const;
  /// Binds the drawing framebuffer with a viewport over all of it.
  void bindDraw(const FrameSettings& s) const;
  /// Resolves the drawn frame to width × height and reads it into `out`, rows top to bottom.
  void readInto(const FrameSettings& s, Image& out);

 private:
  std::unique_ptr<GlContext> context_;
  GlApi gl_;
  std::string rendererName_;
  bool packInvert_ = false;  // GL_MESA_pack_invert: glReadPixels returns rows top to bottom
  GLuint drawFbo_ = 0, drawColour_ = 0, drawDepth_ = 0, drawTexture_ = 0;
  GLuint resolveFbo_ = 0, resolveColour_ = 0;
  std::vector<std::uint8_t> readback_;
};

}  // namespace formations::render::detail
