// EGL backend: Mesa's surfaceless platform first, then the first EGL device, then the default
// display with a 1×1 pbuffer. libEGL is opened with dlopen, like libOSMesa.
#include <formations/render/error.h>

#include "gl_context_backends.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <dlfcn.h>

#include <cstdio>
#include <mutex>
#include <string>

namespace formations::render::detail {
namespace {

struct EglLibrary {
  void* handle = nullptr;
  std::string error;
  PFNEGLGETPROCADDRESSPROC getProcAddress = nullptr;
  PFNEGLGETERRORPROC getError = nullptr;
  PFNEGLQUERYSTRINGPROC queryString = nullptr;
  PFNEGLGETDISPLAYPROC getDisplay = nullptr;
  PFNEGLINITIALIZEPROC initialize = nullptr;
  PFNEGLTERMINATEPROC terminate = nullptr;
  PFNEGLBINDAPIPROC bindApi = nullptr;
  PFNEGLCHOOSECONFIGPROC chooseConfig = nullptr;
  PFNEGLCREATECONTEXTPROC createContext = nullptr;
  PFNEGLDESTROYCONTEXTPROC destroyContext = nullptr;
  PFNEGLCREATEPBUFFERSURFACEPROC createPbufferSurface = nullptr;
  PFNEGLDESTROYSURFACEPROC destroySurface = nullptr;
  PFNEGLMAKECURRENTPROC makeCurrent = nullptr;
  PFNEGLGETPLATFORMDISPLAYEXTPROC getPlatformDisplay = nullptr;
  PFNEGLQUERYDEVICESEXTPROC queryDevices = nullptr;
};

template <class F>
void loadSymbol(void* handle, F& f, const char* name, std::string& missing) {
  f = reinterpret_cast<F>(dlsym(handle, name));
  if (f == nullptr) missing += std::string(missing.empty() ? "" : ", ") + name;
}

const EglLibrary& library() {
  static EglLibrary lib;
  static std::once_flag once;
  std::call_once(once, [] {
    lib.handle = dlopen("libEGL.so.1", RTLD_NOW | RTLD_LOCAL);
    if (lib.handle == nullptr) {
      const char* why = dlerror();
      lib.error = std::string("cannot load libEGL.so.1 (Debian packages libegl1, libegl-mesa0): ") +
                  (why != nullptr ? why : "not found");
      return;
    }
    std::string missing;
    loadSymbol(lib.handle, lib.getProcAddress, "eglGetProcAddress", missing);
    loadSymbol(lib.handle, lib.getError, "eglGetError", missing);
    loadSymbol(lib.handle, lib.queryString, "eglQueryString", missing);
    loadSymbol(lib.handle, lib.getDisplay, "eglGetDisplay", missing);
    loadSymbol(lib.handle, lib.initialize, "eglInitialize", missing);
    loadSymbol(lib.handle, lib.terminate, "eglTerminate", missing);
    loadSymbol(lib.handle, lib.bindApi, "eglBindAPI", missing);
    loadSymbol(lib.handle, lib.chooseConfig, "eglChooseConfig", missing);
    loadSymbol(lib.handle, lib.createContext, "eglCreateContext", missing);
    loadSymbol(lib.handle, lib.destroyContext, "eglDestroyContext", missing);
    loadSymbol(lib.handle, lib.createPbufferSurface, "eglCreatePbufferSurface", missing);
    loadSymbol(lib.handle, lib.destroySurface, "eglDestroySurface", missing);
    loadSymbol(lib.handle, lib.makeCurrent, "eglMakeCurrent", missing);
    if (!missing.empty()) {
      lib.error = "libEGL.so.1 lacks " + missing;
      return;
    }
    lib.getPlatformDisplay = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        lib.getProcAddress("eglGetPlatformDisplayEXT"));
    lib.queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(lib.getProcAddress("eglQueryDevicesEXT"));
  });
  return lib;
}

bool hasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  const std::string all = std::string(" ") + list + " ";
  return all.find(" " + name + " ") != std::string::npos;
}

std::string eglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    default: {
      char buffer[32];
      std::snprintf(buffer, sizeof buffer, "0x%04x", static_cast<unsigned>(code));
      return buffer;
    }
  }
}

class EglContext final : public GlContext {
 public:
  EglContext() : lib_(library()) {
    if (!lib_.error.empty()) throw RenderError("EGL: " + lib_.error);
    std::string tried;
    const char* clientExtensions = lib_.queryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (lib_.getPlatformDisplay != nullptr && hasExtension(clientExtensions, "EGL_MESA_platform_surfaceless")) {
      if (tryDisplay(lib_.getPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr),
                     "surfaceless", tried)) return;
    }
    if (lib_.getPlatformDisplay != nullptr && lib_.queryDevices != nullptr &&
        hasExtension(clientExtensions, "EGL_EXT_platform_device")) {
      EGLDeviceEXT device = nullptr;
      EGLint count = 0;
      if (lib_.queryDevices(1, &device, &count) && count > 0) {
        if (tryDisplay(lib_.getPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, device, nullptr), "device", tried)) return;
      }
    }
    if (tryDisplay(lib_.getDisplay(EGL_DEFAULT_DISPLAY), "default display", tried)) return;
    throw RenderError("EGL: no display gave an OpenGL 3.3 context (" + tried + ")");
  }
  ~EglContext() override {
    releaseCurrent();
    if (surface_ != EGL_NO_SURFACE) lib_.destroySurface(display_, surface_);
    lib_.destroyContext(display_, context_);
    // The display is left initialised: EGL displays are shared per process and other contexts may use it.
  }
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  void makeCurrent() override {
    // Release first: Mesa skips a make-current of the already current context, which would keep
    // another backend's dispatch table in place after OSMesa was used on this thread.
    lib_.makeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    if (!lib_.makeCurrent(display_, surface_, surface_, context_)) {
      throw RenderError("EGL: eglMakeCurrent failed: " + eglErrorName(lib_.getError()));
    }
  }
  void releaseCurrent() noexcept override {
    lib_.makeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  Proc getProcAddress(const char* name) const override {
    return reinterpret_cast<Proc>(lib_.getProcAddress(name));
  }
  GlBackend backend() const override { return GlBackend::kEgl; }
  std::string description() const override { return "EGL " + platform_ + " (libEGL.so.1)"; }

 private:
  bool tryDisplay(EGLDisplay display, const std::string& platform, std::string& tried) {
    auto fail = [&](const std::string& step) {
      tried += (tried.empty() ? "" : "; ") + platform + ": " + step + " " + eglErrorName(lib_.getError());
      return false;
    };
    if (display == EGL_NO_DISPLAY) return fail("no display");
    EGLint major = 0, minor = 0;
    if (!lib_.initialize(display, &major, &minor)) return fail("eglInitialize");
    if (!lib_.bindApi(EGL_OPENGL_API)) return fail("eglBindAPI(OpenGL)");
    const char* extensions = lib_.queryString(display, EGL_EXTENSIONS);
    const bool surfaceless = hasExtension(extensions, "EGL_KHR_surfaceless_context");
    const bool noConfig = hasExtension(extensions, "EGL_KHR_no_config_context");
    EGLConfig config = nullptr;
    if (!noConfig || !surfaceless) {
      const EGLint attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT,
                                EGL_RED_SIZE, 8, EGL_GREEN_SIZE, 8, EGL_BLUE_SIZE, 8, EGL_NONE};
      EGLint count = 0;
      if (!lib_.chooseConfig(display, attribs, &config, 1, &count) || count < 1) {
        return fail("eglChooseConfig(pbuffer, OpenGL)");
      }
    }
    const EGLint contextAttribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                     EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                     EGL_NONE};
    EGLContext context = lib_.createContext(display, config, EGL_NO_CONTEXT, contextAttribs);
    if (context == EGL_NO_CONTEXT) return fail("eglCreateContext(OpenGL 3.3 core)");
    EGLSurface surface = EGL_NO_SURFACE;
    if (!surfaceless) {
      const EGLint pbufferAttribs[] = {EGL_WIDTH, 1, EGL_HEIGHT, 1, EGL_NONE};
      surface = lib_.createPbufferSurface(display, config, pbufferAttribs);
      if (surface == EGL_NO_SURFACE) {
        lib_.destroyContext(display, context);
        return fail("eglCreatePbufferSurface");
      }
    }
    if (!lib_.makeCurrent(display, surface, surface, context)) {
      if (surface != EGL_NO_SURFACE) lib_.destroySurface(display, surface);
      lib_.destroyContext(display, context);
      return fail("eglMakeCurrent");
    }
    lib_.makeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    display_ = display;
    context_ = context;
    surface_ = surface;
    platform_ = platform + " " + std::to_string(major) + "." + std::to_string(minor) +
                (surface == EGL_NO_SURFACE ? ", surfaceless" : ", pbuffer");
    return true;
  }

  const EglLibrary& lib_;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  EGLSurface surface_ = EGL_NO_SURFACE;
  std::string platform_;
};

}  // namespace

std::unique_ptr<GlContext> createEglContext() { return std::make_unique<EglContext>(); }

}  // namespace formations::render::detail
