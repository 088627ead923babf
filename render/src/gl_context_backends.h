#pragma once
// Factories of the two GlContext backends (each in its own file, each loading its library
// with dlopen on first use).
#include <formations/render/gl_context.h>

#include <memory>

namespace formations::render::detail {

/// An OSMesa context (OpenGL 3.3+ core, else compatibility); throws RenderError.
std::unique_ptr<GlContext> createOsMesaContext();
/// An EGL context (surfaceless, device or default display); throws RenderError.
std::unique_ptr<GlContext> createEglContext();

}  // namespace formations::render::detail
