#include "gl_api.h"

#include <formations/render/error.h>

#include <string>

namespace formations::render::detail {

void GlApi::load(const GlContext& context) {
  std::string missing;
#define FORMATIONS_GL_LOAD(type, name)                                              \
  name = reinterpret_cast<type>(context.getProcAddress("gl" #name));               \
  if (name == nullptr) missing += std::string(missing.empty() ? "" : ", ") + "gl" #name;
  FORMATIONS_GL_FUNCTIONS(FORMATIONS_GL_LOAD)
#undef FORMATIONS_GL_LOAD
  if (!missing.empty()) {
    throw RenderError(std::string("OpenGL context (") + context.description() +
                      ") lacks entry points: " + missing);
  }
}

}  // namespace formations::render::detail
