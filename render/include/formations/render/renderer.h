#pragma once
/// @file
/// Draws a SceneSnapshot into an RGBA image with OpenGL (off-screen).
#include <formations/render/camera.h>
#include <formations/render/gl_context.h>
#include <formations/render/image.h>
#include <formations/render/scene.h>

#include <memory>
#include <string>

namespace formations::render {

/// How edges are anti-aliased. Ground overlays (grid, trails, paths, rings) and HUD shapes
/// always fade over one pixel analytically; the modes differ in how vehicle meshes are smoothed.
enum class AntiAliasing {
  kNone,          ///< meshes with one sample per pixel
  kMeshSupersample,  ///< meshes, shadows and ghosts drawn at 2×2 resolution in the screen boxes
                     ///< they cover, box-filtered and composited (cost grows with their area only)
  kMsaa,          ///< the whole frame multisampled (RendererOptions::samples); slow under llvmpipe
  kSupersample,   ///< the whole frame drawn at twice the width and height, then box-filtered down
};

/// Settings of a Renderer, fixed for its lifetime.
struct RendererOptions {
  int width = 1280;                              ///< image width, pixels
  int height = 720;                              ///< image height, pixels
  GlBackend gl = GlBackend::kOsMesa;             ///< context backend (Renderer(options) only)
  AntiAliasing antiAliasing = AntiAliasing::kMeshSupersample;  ///< edge smoothing
  int samples = 4;  ///< MSAA samples; falls back to supersampling if the driver has fewer
  std::string meshDir;   ///< folder with aircraft.obj and car.obj; empty: defaultMeshDir()
  std::string fontPath;  ///< TrueType font for the HUD; empty: findDefaultFont()
  Rgb ground{0.918f, 0.925f, 0.906f};    ///< ground (and top-down background) colour
  Rgb gridMinor{0.78f, 0.795f, 0.77f};   ///< minor grid line colour
  Rgb gridMajor{0.70f, 0.715f, 0.69f};    ///< major grid line colour (every 5th line)
  Rgb sky{0.80f, 0.86f, 0.92f};          ///< oblique views: colour towards the horizon
  double gridSpacing = 0.0;  ///< minor grid spacing, m; 0 picks 1, 2 or 5·10^k per view
  double uiScale = 0.0;      ///< HUD scale factor; 0 uses max(0.75, height / 720)
  double minVehiclePixels = 14.0;  ///< vehicles are enlarged to at least this length in pixels (0: true size)
  double aircraftAltitude = 0.35;  ///< aircraft fly this many of their lengths above ground (oblique views)
  bool drawHud = true;       ///< the text panel (title, time, formation, error, contacts)
  bool drawScaleBar = true;  ///< the metric scale bar
  bool drawShadows = true;   ///< planar shadows under vehicles
  int maxLabels = 16;        ///< vehicle labels are drawn only when there are at most this many
  /// glibc only: raise M_MMAP_THRESHOLD (64 MiB) and M_TRIM_THRESHOLD (256 MiB) for the whole
  /// process, so that the megabytes llvmpipe allocates and frees per frame are reused instead of
  /// being returned to the kernel and page-faulted in again (about a third of the frame time).
  bool tuneAllocator = true;
};

/// The meshes folder, the first of these that exists: $FORMATIONS_ASSETS_DIR/meshes; in a shared
/// build, share/formations/meshes relative to the installed library file itself (so a moved
/// install still finds its meshes); the source tree's assets/meshes; the share/formations/meshes
/// of the prefix the package was configured for.
std::string defaultMeshDir();

/// Draws snapshots with OpenGL into RGBA images: ground with a metric grid and scale bar, vehicle
/// meshes with lighting and shadows, trails, the leader path, slot ghosts, planned curves,
/// contact highlights and HUD text. Output depends only on the inputs (same scene, same bytes).
/// Not thread-safe; call it from one thread at a time. The context is current only inside calls.
class Renderer {
 public:
  /// Creates a context of options.gl and loads meshes and font; throws RenderError naming the
  /// missing file or the backend that failed.
  explicit Renderer(const RendererOptions& options);
  /// Draws with `context` (which it then owns); throws RenderError as above.
  Renderer(std::unique_ptr<GlContext> context, const RendererOptions& options);
  ~Renderer();
  /// Takes over `other`'s context and GL objects; `other` must not be used afterwards.
  Renderer(Renderer&& other) noexcept;
  /// Takes over `other`'s context and GL objects; `other` must not be used afterwards.
  Renderer& operator=(Renderer&& other) noexcept;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Draws `scene` seen from `view` into `out` (resized to width×height; the allocation is reused).
  void render(const SceneSnapshot& scene, const CameraView& view, Image& out);
  /// Draws `scene` seen from `view` into a new image.
  Image render(const SceneSnapshot& scene, const CameraView& view);

  /// The options in use (meshDir and fontPath resolved).
  const RendererOptions& options() const;
  /// The context's description and the GL_RENDERER string.
  std::string glDescription() const;
  /// The minor grid spacing drawn for `view`, m.
  double gridSpacing(const CameraView& view) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace formations::render
