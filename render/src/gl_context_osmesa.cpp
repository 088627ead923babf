// OSMesa backend. libOSMesa is opened with dlopen so that the library does not link it (newer
// Mesa releases no longer ship it) and so that its GL symbols never clash with libGL's.
#include <formations/render/error.h>

#include "gl_context_backends.h"

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <array>
#include <mutex>
#include <string>

namespace formations::render::detail {
namespace {

struct OsMesaLibrary {
  using CreateAttribs = OSMesaContext (*)(const int*, OSMesaContext);
  using Destroy = void (*)(OSMesaContext);
  using MakeCurrent = GLboolean (*)(OSMesaContext, void*, GLenum, GLsizei, GLsizei);
  using GetProc = OSMESAproc (*)(const char*);

  void* handle = nullptr;
  std::string name, error;
  CreateAttribs createContextAttribs = nullptr;
  Destroy destroyContext = nullptr;
  MakeCurrent makeCurrent = nullptr;
  GetProc getProcAddress = nullptr;
};

// Loaded once and never closed: unloading Mesa while other contexts live is unsafe.
const OsMesaLibrary& library() {
  static OsMesaLibrary lib;
  static std::once_flag once;
  std::call_once(once, [] {
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"}) {
      lib.handle = dlopen(name, RTLD_NOW | RTLD_LOCAL);
      if (lib.handle != nullptr) {
        lib.name = name;
        break;
      }
    }
    if (lib.handle == nullptr) {
      const char* why = dlerror();
      lib.error = std::string("cannot load libOSMesa.so.8 (Debian package libosmesa6): ") +
                  (why != nullptr ? why : "not found");
      return;
    }
    lib.createContextAttribs =
        reinterpret_cast<OsMesaLibrary::CreateAttribs>(dlsym(lib.handle, "OSMesaCreateContextAttribs"));
    lib.destroyContext = reinterpret_cast<OsMesaLibrary::Destroy>(dlsym(lib.handle, "OSMesaDestroyContext"));
    lib.makeCurrent = reinterpret_cast<OsMesaLibrary::MakeCurrent>(dlsym(lib.handle, "OSMesaMakeCurrent"));
    lib.getProcAddress = reinterpret_cast<OsMesaLibrary::GetProc>(dlsym(lib.handle, "OSMesaGetProcAddress"));
    if (!lib.createContextAttribs || !lib.destroyContext || !lib.makeCurrent || !lib.getProcAddress) {
      lib.error = lib.name + " lacks OSMesaCreateContextAttribs/OSMesaMakeCurrent/OSMesaGetProcAddress";
    }
  });
  return lib;
}

class OsMesaContext final : public GlContext {
 public:
  OsMesaContext() : lib_(library()) {
    if (!lib_.error.empty()) throw RenderError("OSMesa: " + lib_.error);
    // Prefer a core profile; fall back to compatibility (the renderer needs GL 3.3 either way).
    const std::array<std::array<int, 11>, 2> attempts{{
        {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
         OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0},
        {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE,
         OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0},
    }};
    for (const auto& attribs : attempts) {
      context_ = lib_.createContextAttribs(attribs.data(), nullptr);
      if (context_ != nullptr) break;
    }
    if (context_ == nullptr) {
      throw RenderError("OSMesa: OSMesaCreateContextAttribs failed for OpenGL 3.3 (" + lib_.name + ")");
    }
  }
  ~OsMesaContext() override {
    releaseCurrent();
    lib_.destroyContext(context_);
  }
  OsMesaContext(const OsMesaContext&) = delete;
  OsMesaContext& operator=(const OsMesaContext&) = delete;

  void makeCurrent() override {
    // The renderer draws into its own framebuffer objects; the window-system buffer is a stub.
    if (!lib_.makeCurrent(context_, buffer_.data(), GL_UNSIGNED_BYTE, kSide, kSide)) {
      throw RenderError("OSMesa: OSMesaMakeCurrent failed");
    }
  }
  void releaseCurrent() noexcept override { lib_.makeCurrent(nullptr, nullptr, 0, 0, 0); }
  Proc getProcAddress(const char* name) const override {
    return reinterpret_cast<Proc>(lib_.getProcAddress(name));
  }
  GlBackend backend() const override { return GlBackend::kOsMesa; }
  std::string description() const override { return "OSMesa (" + lib_.name + ")"; }

 private:
  static constexpr int kSide = 4;
  const OsMesaLibrary& lib_;
  OSMesaContext context_ = nullptr;
  std::array<unsigned char, kSide * kSide * 4> buffer_{};
};

}  // namespace

std::unique_ptr<GlContext> createOsMesaContext() { return std::make_unique<OsMesaContext>(); }

}  // namespace formations::render::detail
