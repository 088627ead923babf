#include <formations/render/error.h>
#include <formations/render/gl_context.h>

#include "gl_context_backends.h"

#include <string>

namespace formations::render {

GlBackend parseGlBackend(std::string_view name) {
  if (name == "osmesa") return GlBackend::kOsMesa;
  if (name == "egl") return GlBackend::kEgl;
  throw RenderError("--gl: unknown backend '" + std::string(name) + "'; valid: osmesa, egl");
}

const char* toString(GlBackend backend) {
  switch (backend) {
    case GlBackend::kOsMesa: return "osmesa";
    case GlBackend::kEgl: return "egl";
  }
  return "?";
}

std::unique_ptr<GlContext> createGlContext(GlBackend backend) {
  switch (backend) {
    case GlBackend::kOsMesa: return detail::createOsMesaContext();
    case GlBackend::kEgl: return detail::createEglContext();
  }
  throw RenderError("createGlContext: invalid backend value");
}

}  // namespace formations::render
