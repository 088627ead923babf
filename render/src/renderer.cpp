#include <formations/render/error.h>
#include <formations/render/font.h>
#include <formations/render/renderer.h>

#include "frame_settings.h"
#include "gl_frame.h"
#include "ground_pass.h"
#include "hud_pass.h"
#include "mesh_layer.h"
#include "overlay_pass.h"
#include "vehicle_geometry.h"
#include "vehicle_pass.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <dlfcn.h>
#include <filesystem>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <string>
#include <vector>

namespace formations::render {

namespace {

// The installed meshes, found from the file this library was loaded from (a shared build:
// lib/ -> share/formations/meshes), so that an installed tree that was moved or copied
// elsewhere still finds them. Empty when not known (a static build).
std::string meshDirBesideLibrary() {
#ifdef FORMATIONS_MESH_DIR_FROM_LIBDIR
  static const char anchor = 0;  // any object of this library: dladdr names the file holding it
  Dl_info info{};
  if (dladdr(&anchor, &info) == 0 || info.dli_fname == nullptr) return {};
  std::error_code ec;
  const std::filesystem::path lib = std::filesystem::canonical(info.dli_fname, ec);
  if (ec) return {};
  return (lib.parent_path() / FORMATIONS_MESH_DIR_FROM_LIBDIR).lexically_normal().string();
#else
  return {};
#endif
}

}  // namespace

std::string defaultMeshDir() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("FORMATIONS_ASSETS_DIR"); env != nullptr && *env != '\0') {
    candidates.push_back(std::string(env) + "/meshes");
  }
  if (std::string beside = meshDirBesideLibrary(); !beside.empty()) candidates.push_back(std::move(beside));
#ifdef FORMATIONS_SOURCE_MESH_DIR
  candidates.emplace_back(FORMATIONS_SOURCE_MESH_DIR);
#endif
#ifdef FORMATIONS_INSTALL_MESH_DIR
  candidates.emplace_back(FORMATIONS_INSTALL_MESH_DIR);
#endif
  for (const std::string& dir : candidates) {
    std::error_code ec;
    if (std::filesystem::is_directory(dir, ec)) return dir;
  }
  return candidates.empty() ? std::string("assets/meshes") : candidates.front();
}

namespace {

// The options with meshDir and fontPath resolved, after checking what needs no file or GL.
detail::FrameSettings checkedSettings(const std::unique_ptr<GlContext>& context, const RendererOptions& opts) {
  if (!context) throw RenderError("Renderer: no GL context given");
  if (opts.width < 16 || opts.height < 16 || opts.width > 16384 || opts.height > 16384) {
    throw RenderError("RendererOptions: width and height must be 16…16384 pixels, got " + std::to_string(opts.width) +
                      "×" + std::to_string(opts.height));
  }
  detail::FrameSettings s;
  s.options = opts;
  if (s.options.meshDir.empty()) s.options.meshDir = defaultMeshDir();
  if (s.options.fontPath.empty()) s.options.fontPath = findDefaultFont();
  s.ui = s.options.uiScale > 0.0 ? s.options.uiScale : std::max(0.75, s.options.height / 720.0);
  return s;
}

}  // namespace

// A frame is a pipeline of passes over one drawing framebuffer: ground, overlays, vehicles
// (through the mesh layer when meshes are supersampled), HUD, then resolve and readback. Each
// pass owns its GL objects; the context is current only inside the renderer's calls.
struct Renderer::Impl {
  detail::FrameSettings settings;
  detail::GlFrame frame;
  detail::VehicleGeometry vehicles;  // files first: a missing asset is reported before any GL work
  detail::GroundPass ground;
  detail::OverlayPass overlays;
  detail::VehiclePass vehiclePass;
  detail::MeshLayer layer;
  detail::HudPass hud;

  Impl(std::unique_ptr<GlContext> context, const RendererOptions& opts)
      : settings(checkedSettings(context, opts)), frame(std::move(context)), vehicles(settings.options.meshDir) {
#if defined(__GLIBC__)
    if (settings.options.tuneAllocator) {
      // llvmpipe allocates and frees megabytes per frame; with glibc's defaults that memory goes
      // back to the kernel and is page-faulted in again every frame.
      mallopt(M_MMAP_THRESHOLD, 64 << 20);
      mallopt(M_TRIM_THRESHOLD, 256 << 20);
    }
#endif
    detail::GlFrame::Scope scope(frame.context());
    frame.create(settings);
    const detail::GlApi& gl = frame.gl();
    hud.create(gl, settings);
    ground.create(gl);
    overlays.create(gl);
    vehiclePass.create(gl);
    layer.create(gl, settings);
    frame.checkError("renderer setup");
  }

  ~Impl() {
    try {
      detail::GlFrame::Scope scope(frame.context());
      const detail::GlApi& gl = frame.gl();
      hud.release(gl);
      layer.release(gl);
      vehiclePass.release(gl);
      overlays.release(gl);
      ground.release(gl);
      frame.release();
    } catch (...) {
      // The context could not be made current; its destruction frees everything anyway.
    }
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void render(const SceneSnapshot& scene, const CameraView& view, Image& out) {
    if (!(view.halfHeight > 0.0) || !std::isfinite(view.halfHeight) || !std::isfinite(view.centerX) ||
        !std::isfinite(view.centerY)) {
      throw RenderError("Renderer::render: the camera view needs a finite centre and halfHeight > 0");
    }
    if (view.style == ViewStyle::kOblique &&
        !(view.pitch > 0.0 && view.pitch <= detail::kPi / 2.0 && view.fovY > 0.0 && view.fovY < detail::kPi &&
          std::isfinite(view.azimuth))) {
      throw RenderError("Renderer::render: an oblique view needs 0 < pitch <= pi/2, 0 < fovY < pi and a finite azimuth");
    }
    const detail::FrameSettings& s = settings;
    detail::GlFrame::Scope scope(frame.context());
    const detail::GlApi& gl = frame.gl();
    const double mpp = view.metresPerPixel(s.options.height);
    const auto vp = view.viewProjection(s.options.width, s.options.height);

    frame.bindDraw(s);
    const bool topDown = view.style == ViewStyle::kTopDown;
    // Depth and stencil of the frame serve meshes drawn into it (not the layered mode's).
    GLbitfield clearBits = s.layered ? 0 : GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT;
    if (topDown) {
      ground.uploadTopDown(gl, s, view, mpp, frame.drawTexture());
    } else {
      clearBits |= GL_COLOR_BUFFER_BIT;
    }
    const Rgb clear = topDown ? s.options.ground : s.options.sky;
    gl.ClearColor(clear.r, clear.g, clear.b, 1.0f);
    gl.ClearStencil(0);
    gl.DepthMask(GL_TRUE);
    if (clearBits != 0) gl.Clear(clearBits);
    gl.DepthMask(GL_FALSE);
    gl.Disable(GL_DEPTH_TEST);
    gl.Disable(GL_CULL_FACE);
    gl.Enable(GL_BLEND);
    // Destination alpha stays 1 (opaque output) whatever is blended over it.
    gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);

    if (!topDown) ground.drawOblique(gl, s, view, vp);
    if (topDown && s.samples > 0) layer.copyIntoMultisampled(gl, s, frame.drawTexture());
    overlays.build(s, scene, mpp);
    overlays.draw(gl, vp);
    vehiclePass.draw(gl, s, vehicles, layer, frame.drawFbo(), scene, view, vp, mpp);
    hud.build(s, vehicles, scene, view, mpp);
    hud.draw(gl, s);
    frame.readInto(s, out);
  }
};

Renderer::Renderer(const RendererOptions& options)
    : impl_(std::make_unique<Impl>(createGlContext(options.gl), options)) {}

Renderer::Renderer(std::unique_ptr<GlContext> context, const RendererOptions& options)
    : impl_(std::make_unique<Impl>(std::move(context), options)) {}

Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;

void Renderer::render(const SceneSnapshot& scene, const CameraView& view, Image& out) {
  impl_->render(scene, view, out);
}

Image Renderer::render(const SceneSnapshot& scene, const CameraView& view) {
  Image image;
  impl_->render(scene, view, image);
  return image;
}

const RendererOptions& Renderer::options() const { return impl_->settings.options; }

std::string Renderer::glDescription() const { return impl_->frame.context().description() + ", " + impl_->frame.rendererName(); }

double Renderer::gridSpacing(const CameraView& view) const { return impl_->settings.gridSpacing(view); }

}  // namespace formations::render
