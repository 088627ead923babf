#pragma once
/// @file
/// Off-screen OpenGL contexts behind one small interface (OSMesa or EGL on Mesa).
#include <memory>
#include <string>
#include <string_view>

namespace formations::render {

/// Which library provides the off-screen OpenGL context.
enum class GlBackend {
  kOsMesa,  ///< Mesa's OSMesa (libOSMesa.so), the default
  kEgl,     ///< EGL: Mesa surfaceless platform, else a device, else the default display + pbuffer
};

/// Parses a --gl value, "osmesa" or "egl"; throws RenderError listing the valid values.
GlBackend parseGlBackend(std::string_view name);
/// The --gl spelling of `backend`.
const char* toString(GlBackend backend);

/// An off-screen OpenGL 3.3 core (or newer) context. The renderer draws into its own
/// framebuffer objects, so the context needs no window or visible surface.
class GlContext {
 public:
  /// A generic GL entry point; cast to the right PFNGL…PROC type before calling.
  using Proc = void (*)();

  virtual ~GlContext() = default;
  /// Makes the context current on the calling thread; throws RenderError if it cannot.
  virtual void makeCurrent() = 0;
  /// Detaches the context from the calling thread.
  virtual void releaseCurrent() noexcept = 0;
  /// The entry point of GL function `name` ("glClear"), or nullptr.
  virtual Proc getProcAddress(const char* name) const = 0;
  /// Which backend this is.
  virtual GlBackend backend() const = 0;
  /// Human-readable description: library, platform and GL version.
  virtual std::string description() const = 0;
};

/// Creates a context of `backend`. The libraries are loaded at run time, so a missing one
/// gives a RenderError that names it, as does a context that does not initialise.
std::unique_ptr<GlContext> createGlContext(GlBackend backend);

}  // namespace formations::render
