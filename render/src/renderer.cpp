#include <formations/render/error.h>
#include <formations/render/font.h>
#include <formations/render/renderer.h>

#include "font_atlas.h"
#include "geometry_builders.h"
#include "gl_api.h"
#include "math3d.h"
#include "mesh.h"
#include "shaders.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <dlfcn.h>
#include <filesystem>
#include <initializer_list>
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

using detail::Rgba;
using detail::withAlpha;

constexpr int kFontBody = 0, kFontTitle = 1, kFontSmall = 2;
constexpr GLenum kPackInvertMesa = 0x8758;  // GL_PACK_INVERT_MESA (GL_MESA_pack_invert)

// Key light from the north-west, high: shadows fall to the south-east (down-right top-down).
const detail::Vec3 kLightDir = detail::normalize({-0.42, 0.50, 0.86});

double niceAbove(double x);

// 1, 2 or 5 × 10^k: the largest such value not above x.
double niceBelow(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= x) return m * p;
  return p;
}

// 1, 2 or 5 × 10^k: the value nearest to x in ratio.
double niceNearest(double x) {
  const double below = niceBelow(x), above = niceAbove(x);
  return x / below <= above / x ? below : above;
}

// 1, 2 or 5 × 10^k: the smallest such value not below x.
double niceAbove(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= x * (1.0 - 1e-12)) return m * p;
  return 10.0 * p;
}

// Non-finite poses (a diverged simulation) are skipped rather than drawn as garbage.
bool finitePose(double x, double y, double theta) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(theta);
}

std::string formatMetres(double metres) {
  char buffer[32];
  if (metres >= 1000.0) {
    std::snprintf(buffer, sizeof buffer, "%g km", metres / 1000.0);
  } else if (metres >= 1.0) {
    std::snprintf(buffer, sizeof buffer, "%g m", metres);
  } else {
    std::snprintf(buffer, sizeof buffer, "%g cm", metres * 100.0);
  }
  return buffer;
}

}  // namespace

struct Renderer::Impl {
  // A vehicle mesh, kept on the CPU: every frame's vehicles are transformed into one vertex
  // stream per frame and drawn with one call per pass (instanced draws cost llvmpipe's vertex
  // stage a pipeline run per instance).
  struct MeshGpu {
    detail::MeshData data;
    float length = 1.0f, width = 1.0f, height = 1.0f;
  };
  // A GL buffer refilled every frame; it only grows, so steady state allocates nothing.
  struct Stream {
    GLuint buffer = 0;
    std::size_t capacity = 0;
  };
  // Vehicle vertices: world position (3, m), normal (3, world frame, not normalised), colour
  // with opacity (4), emissive red (1).
  static constexpr int kMeshFloats = 11;
  struct IndexRange {
    std::size_t first = 0, count = 0;
  };

  RendererOptions options;
  std::unique_ptr<GlContext> context;
  detail::GlApi gl;
  std::string rendererName;
  std::unique_ptr<detail::FontAtlas> font;
  double ui = 1.0;    // HUD scale, final pixels per layout pixel
  int ss = 1;         // supersampling factor of the whole frame
  int samples = 0;    // MSAA samples of the drawing framebuffer (0: single-sampled)
  bool layered = false;  // meshes go through the 2×2 supersampled layer
  bool packInvert = false;  // GL_MESA_pack_invert: glReadPixels returns rows top to bottom
  int fbWidth = 0, fbHeight = 0;

  GLuint drawFbo = 0, drawColour = 0, drawDepth = 0;
  // The top-down ground image: the single-sampled drawing colour buffer itself, or (MSAA)
  // a texture copied into the multisampled one by a full-frame quad.
  GLuint drawTexture = 0;
  GLuint resolveFbo = 0, resolveColour = 0;
  GLuint layerFbo = 0, layerColour = 0, layerDepth = 0;
  GLuint meshProgram = 0, groundProgram = 0, overlayProgram = 0, hudProgram = 0, compositeProgram = 0;
  GLuint layerClearProgram = 0;
  MeshGpu meshes[2];
  Stream meshVertices, meshIndices;
  Stream overlayVertices, overlayIndices, hudVertices;
  Stream compositeVertices;
  GLuint groundVao = 0, groundVbo = 0, overlayVao = 0, hudVao = 0, compositeVao = 0, meshVao = 0, atlas = 0;
  std::vector<float> meshScratch, compositeScratch;
  std::vector<std::uint32_t> meshIndexScratch;
  std::vector<Point2> hullInput, hull, hulls;  // hulls: this vehicle's drawn hulls, back to back
  std::vector<std::size_t> hullStarts;
  using PixelBox = detail::PixelBox;
  std::vector<PixelBox> layerBoxes;  // GL pixel coordinates of the final image (y up), disjoint

  detail::OverlayBuilder overlay;
  std::unique_ptr<detail::HudBuilder> hud;
  std::vector<std::uint8_t> readback;
  // Top-down ground with its grid, drawn on the CPU (framebuffer size, GL row order) and uploaded
  // into drawTexture; rebuilt only when the view or the grid spacing changes.
  std::vector<std::uint32_t> groundImage;  // RGBA bytes in memory order
  std::array<double, 4> groundKey{};
  bool groundValid = false;
  std::vector<float> columnCover, rowCover;
  std::vector<char> columnMajor, rowMajor;
  std::vector<std::size_t> lineColumns;

  struct Scope {
    explicit Scope(GlContext& c) : context(c) { context.makeCurrent(); }
    ~Scope() { context.releaseCurrent(); }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;
    GlContext& context;
  };

  Impl(std::unique_ptr<GlContext> ctx, const RendererOptions& opts) : options(opts), context(std::move(ctx)) {
    if (!context) throw RenderError("Renderer: no GL context given");
    if (options.width < 16 || options.height < 16 || options.width > 16384 || options.height > 16384) {
      throw RenderError("RendererOptions: width and height must be 16…16384 pixels, got " +
                        std::to_string(options.width) + "×" + std::to_string(options.height));
    }
    if (options.meshDir.empty()) options.meshDir = defaultMeshDir();
    if (options.fontPath.empty()) options.fontPath = findDefaultFont();
    // Files first, so that a missing asset is reported before any GL work.
    const detail::MeshData aircraft = detail::loadMesh(options.meshDir + "/aircraft.obj");
    const detail::MeshData car = detail::loadMesh(options.meshDir + "/car.obj");
    ui = options.uiScale > 0.0 ? options.uiScale : std::max(0.75, options.height / 720.0);
#if defined(__GLIBC__)
    if (options.tuneAllocator) {
      // llvmpipe allocates and frees megabytes per frame; with glibc's defaults that memory goes
      // back to the kernel and is page-faulted in again every frame.
      mallopt(M_MMAP_THRESHOLD, 64 << 20);
      mallopt(M_TRIM_THRESHOLD, 256 << 20);
    }
#endif

    Scope scope(*context);
    gl.load(*context);
    rendererName = reinterpret_cast<const char*>(gl.GetString(GL_RENDERER));
    GLint extensions = 0;
    gl.GetIntegerv(GL_NUM_EXTENSIONS, &extensions);
    for (GLint i = 0; i < extensions; ++i) {
      const auto* name = reinterpret_cast<const char*>(gl.GetStringi(GL_EXTENSIONS, static_cast<GLuint>(i)));
      if (name != nullptr && std::strcmp(name, "GL_MESA_pack_invert") == 0) packInvert = true;
    }
    GLint maxSamples = 0;
    gl.GetIntegerv(GL_MAX_SAMPLES, &maxSamples);
    if (options.antiAliasing == AntiAliasing::kMsaa) {
      samples = std::min(std::max(options.samples, 2), static_cast<int>(maxSamples));
      if (samples < 2) {
        samples = 0;
        ss = 2;  // no multisampling in this driver: supersample instead
      }
    } else if (options.antiAliasing == AntiAliasing::kSupersample) {
      ss = 2;
    } else if (options.antiAliasing == AntiAliasing::kMeshSupersample) {
      layered = true;
    }
    fbWidth = options.width * ss;
    fbHeight = options.height * ss;
    const float bodyPx = static_cast<float>(15.0 * ui * ss);
    font = std::make_unique<detail::FontAtlas>(options.fontPath,
                                               std::vector<float>{bodyPx, bodyPx * 1.3f, bodyPx * 0.82f});
    hud = std::make_unique<detail::HudBuilder>(*font);

    createFramebuffers();
    meshProgram = link(detail::kMeshVertex, detail::kMeshFragment, "mesh");
    groundProgram = link(detail::kGroundVertex, detail::kGroundFragment, "ground");
    overlayProgram = link(detail::kOverlayVertex, detail::kOverlayFragment, "overlay");
    hudProgram = link(detail::kHudVertex, detail::kHudFragment, "hud");
    compositeProgram = link(detail::kCompositeVertex, detail::kCompositeFragment, "composite");
    layerClearProgram = link(detail::kLayerClearVertex, detail::kLayerClearFragment, "layer clear");
    upload(0, aircraft);
    upload(1, car);
    createStreams();
    checkError("renderer setup");
  }

  ~Impl() {
    if (!context) return;
    try {
      Scope scope(*context);
      for (Stream* st : {&meshVertices, &meshIndices, &overlayVertices, &overlayIndices, &hudVertices,
                         &compositeVertices}) {
        gl.DeleteBuffers(1, &st->buffer);
      }
      gl.DeleteBuffers(1, &groundVbo);
      const GLuint arrays[] = {groundVao, overlayVao, hudVao, compositeVao, meshVao};
      gl.DeleteVertexArrays(5, arrays);
      const GLuint textures[] = {atlas, layerColour, drawTexture};
      gl.DeleteTextures(3, textures);
      for (GLuint p : {meshProgram, groundProgram, overlayProgram, hudProgram, compositeProgram, layerClearProgram}) {
        gl.DeleteProgram(p);
      }
      const GLuint fbos[] = {drawFbo, resolveFbo, layerFbo};
      gl.DeleteFramebuffers(3, fbos);
      const GLuint rbs[] = {drawColour, drawDepth, resolveColour, layerDepth};
      gl.DeleteRenderbuffers(4, rbs);
    } catch (...) {
      // The context could not be made current; its destruction frees everything anyway.
    }
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void checkError(const char* step) {
    const GLenum e = gl.GetError();
    if (e != GL_NO_ERROR) {
      char buffer[96];
      std::snprintf(buffer, sizeof buffer, "OpenGL error 0x%04x during %s", e, step);
      throw RenderError(std::string(buffer) + " (" + context->description() + ")");
    }
  }

  GLuint compile(GLenum type, const char* source, const char* name) {
    const GLuint shader = gl.CreateShader(type);
    gl.ShaderSource(shader, 1, &source, nullptr);
    gl.CompileShader(shader);
    GLint ok = 0;
    gl.GetShaderiv(shader, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      char log[2048] = {};
      gl.GetShaderInfoLog(shader, sizeof log, nullptr, log);
      gl.DeleteShader(shader);
      throw RenderError(std::string("GLSL compile error in the ") + name + " shader: " + log);
    }
    return shader;
  }

  GLuint link(const char* vertex, const char* fragment, const char* name) {
    const GLuint vs = compile(GL_VERTEX_SHADER, vertex, name), fs = compile(GL_FRAGMENT_SHADER, fragment, name);
    const GLuint program = gl.CreateProgram();
    gl.AttachShader(program, vs);
    gl.AttachShader(program, fs);
    gl.LinkProgram(program);
    gl.DeleteShader(vs);
    gl.DeleteShader(fs);
    GLint ok = 0;
    gl.GetProgramiv(program, GL_LINK_STATUS, &ok);
    if (!ok) {
      char log[2048] = {};
      gl.GetProgramInfoLog(program, sizeof log, nullptr, log);
      throw RenderError(std::string("GLSL link error in the ") + name + " program: " + log);
    }
    return program;
  }

  void createFramebuffers() {
    gl.GenFramebuffers(1, &drawFbo);
    gl.GenRenderbuffers(1, &drawColour);
    gl.GenRenderbuffers(1, &drawDepth);
    gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo);
    gl.GenTextures(1, &drawTexture);
    gl.BindTexture(GL_TEXTURE_2D, drawTexture);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, fbWidth, fbHeight, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    if (samples > 0) {
      gl.BindRenderbuffer(GL_RENDERBUFFER, drawColour);
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, fbWidth, fbHeight);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, drawColour);
    } else {
      gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, drawTexture, 0);
    }
    gl.BindRenderbuffer(GL_RENDERBUFFER, drawDepth);
    if (samples > 0) {
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_DEPTH24_STENCIL8, fbWidth, fbHeight);
    } else {
      gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, fbWidth, fbHeight);
    }
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, drawDepth);
    if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
      throw RenderError("OpenGL: the drawing framebuffer (" + std::to_string(fbWidth) + "×" +
                        std::to_string(fbHeight) + ", " + std::to_string(samples) + " samples) is incomplete");
    }
    if (samples > 0 || ss > 1) {
      gl.GenFramebuffers(1, &resolveFbo);
      gl.GenRenderbuffers(1, &resolveColour);
      gl.BindFramebuffer(GL_FRAMEBUFFER, resolveFbo);
      gl.BindRenderbuffer(GL_RENDERBUFFER, resolveColour);
      gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, options.width, options.height);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, resolveColour);
      if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        throw RenderError("OpenGL: the resolve framebuffer is incomplete");
      }
    }
    if (layered) {
      // The mesh layer: premultiplied RGBA at twice the size, sampled when composited.
      gl.GenFramebuffers(1, &layerFbo);
      gl.GenTextures(1, &layerColour);
      gl.GenRenderbuffers(1, &layerDepth);
      gl.BindTexture(GL_TEXTURE_2D, layerColour);
      gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, 2 * options.width, 2 * options.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                    nullptr);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
      gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
      gl.BindFramebuffer(GL_FRAMEBUFFER, layerFbo);
      gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, layerColour, 0);
      gl.BindRenderbuffer(GL_RENDERBUFFER, layerDepth);
      gl.RenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, 2 * options.width, 2 * options.height);
      gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER, layerDepth);
      if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        throw RenderError("OpenGL: the supersampled mesh layer framebuffer is incomplete");
      }
      // Nothing is composited where nothing was drawn, but start from a clear layer anyway.
      gl.ClearColor(0.0f, 0.0f, 0.0f, 0.0f);
      gl.Clear(GL_COLOR_BUFFER_BIT);
    }
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  }

  void upload(int kind, const detail::MeshData& mesh) {
    MeshGpu& m = meshes[kind];
    m.data = mesh;
    m.length = mesh.length;
    m.width = mesh.width;
    m.height = mesh.height;
  }

  // Refills `stream` (bound to `target`) with `bytes` of `data`, growing it only when needed.
  void refill(GLenum target, Stream& stream, const void* data, std::size_t bytes) {
    gl.BindBuffer(target, stream.buffer);
    if (bytes > stream.capacity) {
      stream.capacity = std::max<std::size_t>(bytes + bytes / 2, 4096);
      gl.BufferData(target, static_cast<GLsizeiptr>(stream.capacity), nullptr, GL_DYNAMIC_DRAW);
    }
    if (bytes > 0) gl.BufferSubData(target, 0, static_cast<GLsizeiptr>(bytes), data);
  }

  // Attributes 0, 1, … of the bound vertex array: float vectors of these sizes, interleaved in
  // that order in the bound GL_ARRAY_BUFFER, nothing else in a vertex.
  void floatAttributes(std::initializer_list<int> sizes) {
    GLsizei stride = 0;
    for (int n : sizes) stride += static_cast<GLsizei>(n * sizeof(float));
    std::size_t offset = 0;
    GLuint index = 0;
    for (int n : sizes) {
      gl.EnableVertexAttribArray(index);
      gl.VertexAttribPointer(index++, n, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offset));
      offset += static_cast<std::size_t>(n) * sizeof(float);
    }
  }

  void createStreams() {
    // Ground: one quad, scaled and placed by uniforms.
    const float corners[] = {-1, -1, 1, -1, -1, 1, 1, 1};
    gl.GenVertexArrays(1, &groundVao);
    gl.GenBuffers(1, &groundVbo);
    gl.BindVertexArray(groundVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, groundVbo);
    gl.BufferData(GL_ARRAY_BUFFER, sizeof corners, corners, GL_STATIC_DRAW);
    floatAttributes({2});

    gl.GenVertexArrays(1, &overlayVao);
    gl.GenBuffers(1, &overlayVertices.buffer);
    gl.GenBuffers(1, &overlayIndices.buffer);
    gl.BindVertexArray(overlayVao);
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, overlayIndices.buffer);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlayVertices.buffer);
    floatAttributes({3, 4, 2});  // position, colour, fade
    static_assert(detail::OverlayBuilder::kFloatsPerVertex == 3 + 4 + 2);

    gl.GenVertexArrays(1, &hudVao);
    gl.GenBuffers(1, &hudVertices.buffer);
    gl.BindVertexArray(hudVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, hudVertices.buffer);
    floatAttributes({2, 2, 4});  // pixel position, atlas uv, colour
    static_assert(detail::HudBuilder::kFloatsPerVertex == 2 + 2 + 4);
    gl.GenVertexArrays(1, &meshVao);
    gl.GenBuffers(1, &meshVertices.buffer);
    gl.GenBuffers(1, &meshIndices.buffer);
    gl.BindVertexArray(meshVao);
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, meshIndices.buffer);
    gl.BindBuffer(GL_ARRAY_BUFFER, meshVertices.buffer);
    floatAttributes({3, 3, 4, 1});
    static_assert(kMeshFloats == 3 + 3 + 4 + 1);
    gl.GenVertexArrays(1, &compositeVao);
    gl.GenBuffers(1, &compositeVertices.buffer);
    gl.BindVertexArray(compositeVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, compositeVertices.buffer);
    floatAttributes({2});
    gl.BindVertexArray(0);

    gl.GenTextures(1, &atlas);
    gl.BindTexture(GL_TEXTURE_2D, atlas);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R8, font->width(), font->height(), 0, GL_RED, GL_UNSIGNED_BYTE,
                  font->pixels().data());
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  }

  GLint loc(GLuint program, const char* name) { return gl.GetUniformLocation(program, name); }

  double gridSpacingFor(const CameraView& view) const {
    if (options.gridSpacing > 0.0) return options.gridSpacing;
    // Minor lines at least 28 layout pixels apart.
    return niceAbove(28.0 * ui * view.metresPerPixel(options.height));
  }

  // How much a vehicle is enlarged so that it is at least minVehiclePixels long on screen.
  double vehicleScale(const VehicleDraw& v, double metresPerPixel) const {
    if (options.minVehiclePixels <= 0.0 || v.length <= 0.0) return 1.0;
    return std::max(1.0, options.minVehiclePixels * ui * metresPerPixel / v.length);
  }

  // Where mesh coordinates go: (x, y, z) ↦ (px + c·sx·x − s·sy·y, py + s·sx·x + c·sy·y, pz + sx·z).
  struct Placement {
    double px, py, pz, c, s, sx, sy;
  };

  // A vehicle mesh at (x, y, θ) with drawn size length × width; aircraft fly above the ground.
  Placement place(VehicleKind kind, double x, double y, double theta, double length, double width,
                  double scale) const {
    const MeshGpu& m = meshes[kind == VehicleKind::kAircraft ? 0 : 1];
    const double z = kind == VehicleKind::kAircraft ? options.aircraftAltitude * length * scale : 0.0;
    return {x, y, z, std::cos(theta), std::sin(theta), length * scale / m.length, width * scale / m.width};
  }

  // Appends a mesh flattened onto the ground, straight down (slot ghosts) or along the key light
  // (planar shadows), in `colour`: for each convex part, the convex hull of its projected
  // positions as a fan. That is the part's exact silhouette, in a few large triangles instead of
  // its many small faces (llvmpipe's cost goes with triangles and the 4×4 blocks each touches).
  void appendFlat(const detail::MeshData& mesh, const Placement& p, bool alongLight, const Rgba& colour) {
    const double kx = alongLight ? kLightDir[0] / kLightDir[2] : 0.0, ky = alongLight ? kLightDir[1] / kLightDir[2] : 0.0;
    hullStarts.clear();
    hulls.clear();
    for (const std::vector<std::uint32_t>& part : mesh.parts) {  // largest first
      hullInput.clear();
      for (std::uint32_t i : part) {
        const float* in = mesh.positions.data() + 3 * static_cast<std::size_t>(i);
        const double lx = p.sx * in[0], ly = p.sy * in[1], z = p.pz + p.sx * in[2];
        hullInput.push_back({p.px + p.c * lx - p.s * ly - kx * z, p.py + p.s * lx + p.c * ly - ky * z});
      }
      detail::convexHull(hullInput, hull);
      if (hull.size() < 3) continue;
      // A part inside the silhouette of an earlier one (a window on the body) adds nothing.
      bool covered = false;
      for (std::size_t h = 0; h < hullStarts.size() && !covered; ++h) {
        const std::size_t a = hullStarts[h], b = h + 1 < hullStarts.size() ? hullStarts[h + 1] : hulls.size();
        covered = std::all_of(hull.begin(), hull.end(), [&](const Point2& q) {
          for (std::size_t e = a; e < b; ++e) {
            const Point2& u = hulls[e];
            const Point2& v = hulls[e + 1 < b ? e + 1 : a];
            if ((v.x - u.x) * (q.y - u.y) - (v.y - u.y) * (q.x - u.x) < -1e-9) return false;
          }
          return true;
        });
      }
      if (covered) continue;
      hullStarts.push_back(hulls.size());
      hulls.insert(hulls.end(), hull.begin(), hull.end());
      const auto base = static_cast<std::uint32_t>(meshScratch.size() / kMeshFloats);
      for (const Point2& q : hull) {
        meshScratch.insert(meshScratch.end(), {static_cast<float>(q.x), static_cast<float>(q.y), 0.0f, 0.0f, 0.0f,
                                               1.0f, colour.r, colour.g, colour.b, colour.a, 0.0f});
      }
      for (std::uint32_t k = 1; k + 1 < hull.size(); ++k) meshIndexScratch.insert(meshIndexScratch.end(), {base, base + k, base + k + 1});
    }
  }

  // Appends a lit mesh: tinted faces take the vehicle colour, contact adds a red glow.
  void appendLit(const detail::MeshData& mesh, const Placement& p, const Rgb& colour, bool contact) {
    constexpr int F = detail::MeshData::kFloatsPerVertex;
    const std::size_t first = meshScratch.size(), n = mesh.vertices.size() / F;
    const auto base = static_cast<std::uint32_t>(first / kMeshFloats);
    meshScratch.resize(first + n * kMeshFloats);
    float* out = meshScratch.data() + first;
    const float emissive = contact ? 0.30f : 0.0f;
    // Normals of a scaled mesh transform by the inverse scale, then the yaw.
    const double isx = 1.0 / p.sx, isy = 1.0 / p.sy;
    const float* v = mesh.vertices.data();
    for (std::size_t i = 0; i < n; ++i, v += F, out += kMeshFloats) {
      const double lx = p.sx * v[0], ly = p.sy * v[1];
      const double nx = v[3] * isx, ny = v[4] * isy;
      const float tint = v[9];
      out[0] = static_cast<float>(p.px + p.c * lx - p.s * ly);
      out[1] = static_cast<float>(p.py + p.s * lx + p.c * ly);
      out[2] = static_cast<float>(p.pz + p.sx * v[2]);
      out[3] = static_cast<float>(p.c * nx - p.s * ny);
      out[4] = static_cast<float>(p.s * nx + p.c * ny);
      out[5] = static_cast<float>(v[5] * isx);
      out[6] = v[6] + (v[6] * colour.r - v[6]) * tint;
      out[7] = v[7] + (v[7] * colour.g - v[7]) * tint;
      out[8] = v[8] + (v[8] * colour.b - v[8]) * tint;
      out[9] = 1.0f;
      out[10] = emissive;
    }
    const std::size_t at = meshIndexScratch.size();
    meshIndexScratch.resize(at + mesh.indices.size());
    for (std::size_t i = 0; i < mesh.indices.size(); ++i) meshIndexScratch[at + i] = base + mesh.indices[i];
  }

  // This frame's vehicle geometry, aircraft before cars in each pass: slot ghosts, shadows,
  // lit meshes (index ranges into meshIndexScratch).
  void buildVehicles(const SceneSnapshot& scene, double mpp, IndexRange& ghosts, IndexRange& shadows,
                     IndexRange& lit) {
    meshScratch.clear();
    meshIndexScratch.clear();
    auto kindIndex = [](VehicleKind kind) { return kind == VehicleKind::kAircraft ? 0 : 1; };
    ghosts.first = meshIndexScratch.size();
    for (int k = 0; k < 2; ++k) {
      for (const SlotGhost& g : scene.slots) {
        if (kindIndex(g.kind) != k || !finitePose(g.x, g.y, g.theta)) continue;
        VehicleDraw sized;
        sized.length = g.length;
        appendFlat(meshes[k].data, place(g.kind, g.x, g.y, g.theta, g.length, g.width, vehicleScale(sized, mpp)),
                   false, withAlpha(g.colour, 0.30f));
      }
    }
    ghosts.count = meshIndexScratch.size() - ghosts.first;
    shadows.first = meshIndexScratch.size();
    if (options.drawShadows) {
      for (int k = 0; k < 2; ++k) {
        for (const VehicleDraw& v : scene.vehicles) {
          if (kindIndex(v.kind) != k || !finitePose(v.x, v.y, v.theta)) continue;
          appendFlat(meshes[k].data, place(v.kind, v.x, v.y, v.theta, v.length, v.width, vehicleScale(v, mpp)), true,
                     {0.10f, 0.11f, 0.12f, 0.26f});
        }
      }
    }
    shadows.count = meshIndexScratch.size() - shadows.first;
    lit.first = meshIndexScratch.size();
    for (int k = 0; k < 2; ++k) {
      for (const VehicleDraw& v : scene.vehicles) {
        if (kindIndex(v.kind) != k || !finitePose(v.x, v.y, v.theta)) continue;
        appendLit(meshes[k].data, place(v.kind, v.x, v.y, v.theta, v.length, v.width, vehicleScale(v, mpp)), v.colour,
                  v.inContact);
      }
    }
    lit.count = meshIndexScratch.size() - lit.first;
  }

  void drawRange(const IndexRange& r) {
    gl.DrawElements(GL_TRIANGLES, static_cast<GLsizei>(r.count), GL_UNSIGNED_INT,
                    reinterpret_cast<const void*>(r.first * sizeof(std::uint32_t)));
  }

  void drawGround(const CameraView& view, const std::array<float, 16>& vp) {
    const double spacing = gridSpacingFor(view);
    const double major = 5.0 * spacing;
    // Grid coordinates relative to a major-line origin near the centre keep float precision.
    const double ox = std::round(view.centerX / major) * major, oy = std::round(view.centerY / major) * major;
    const double aspect = static_cast<double>(options.width) / options.height;
    const bool topDown = view.style == ViewStyle::kTopDown;
    const double halfSize = topDown ? 1.5 * view.halfHeight * std::max(1.0, aspect) + major : 60.0 * view.halfHeight;
    gl.UseProgram(groundProgram);
    gl.UniformMatrix4fv(loc(groundProgram, "uViewProj"), 1, GL_FALSE, vp.data());
    gl.Uniform2f(loc(groundProgram, "uOrigin"), static_cast<float>(ox), static_cast<float>(oy));
    gl.Uniform1f(loc(groundProgram, "uHalfSize"), static_cast<float>(halfSize));
    gl.Uniform1f(loc(groundProgram, "uSpacing"), static_cast<float>(spacing));
    const Rgb& g = options.ground;
    const Rgb& mi = options.gridMinor;
    const Rgb& ma = options.gridMajor;
    const Rgb& sky = options.sky;
    gl.Uniform3f(loc(groundProgram, "uGround"), g.r, g.g, g.b);
    gl.Uniform3f(loc(groundProgram, "uMinor"), mi.r, mi.g, mi.b);
    gl.Uniform3f(loc(groundProgram, "uMajor"), ma.r, ma.g, ma.b);
    gl.Uniform3f(loc(groundProgram, "uSky"), sky.r, sky.g, sky.b);
    gl.Uniform1f(loc(groundProgram, "uMinorWidth"), static_cast<float>(1.0 * ui * ss));
    gl.Uniform1f(loc(groundProgram, "uMajorWidth"), static_cast<float>(1.6 * ui * ss));
    gl.Uniform2f(loc(groundProgram, "uFogCentre"), static_cast<float>(view.centerX - ox),
                 static_cast<float>(view.centerY - oy));
    if (topDown) {
      gl.Uniform2f(loc(groundProgram, "uFog"), 0.0f, 0.0f);
    } else {
      gl.Uniform2f(loc(groundProgram, "uFog"), static_cast<float>(5.0 * view.halfHeight),
                   static_cast<float>(40.0 * view.halfHeight));
    }
    gl.BindVertexArray(groundVao);
    gl.DrawArrays(GL_TRIANGLE_STRIP, 0, 4);
  }

  // Coverage of the grid lines of one axis over `n` framebuffer pixels: pixel i spans
  // [i, i + 1], world coordinate w sits at pixel (w - origin) / fbMpp. A line of half width hw
  // pixels covers pixel i by clamp(hw + 0.5 - |i + 0.5 - centre|, 0, 1): its exact box-filtered
  // area for hw >= 0.5 (lines are at least one final pixel wide). Every 5th line is major.
  void gridCoverage(double origin, double fbMpp, int n, double spacing, std::vector<float>& cover,
                    std::vector<char>& major) const {
    cover.assign(static_cast<std::size_t>(n), 0.0f);
    major.assign(static_cast<std::size_t>(n), 0);
    const double hwMinor = 0.5 * std::max(1.0, ui) * ss, hwMajor = 0.5 * std::max(1.0, 1.6 * ui) * ss;
    const double reach = hwMajor + 1.0;
    const auto k0 = static_cast<long long>(std::floor((origin - reach * fbMpp) / spacing));
    const auto k1 = static_cast<long long>(std::ceil((origin + (n + reach) * fbMpp) / spacing));
    for (long long k = k0; k <= k1; ++k) {
      const bool isMajor = k % 5 == 0;
      const double hw = isMajor ? hwMajor : hwMinor;
      const double centre = (static_cast<double>(k) * spacing - origin) / fbMpp;
      const int i0 = std::max(0, static_cast<int>(std::floor(centre - hw - 0.5)));
      const int i1 = std::min(n - 1, static_cast<int>(std::ceil(centre + hw + 0.5)));
      for (int i = i0; i <= i1; ++i) {
        const double c = std::clamp(hw + 0.5 - std::abs(i + 0.5 - centre), 0.0, 1.0);
        if (c <= 0.0) continue;
        cover[static_cast<std::size_t>(i)] = static_cast<float>(c);
        major[static_cast<std::size_t>(i)] = isMajor ? 1 : 0;
      }
    }
  }

  // The top-down background, ground colour with the metric grid, into drawTexture. The same
  // picture as drawing each line as an anti-aliased strip blended over the ground (minor
  // vertical, minor horizontal, major vertical, major horizontal), but the CPU writes each pixel
  // once: under llvmpipe thin screen-long strips cost milliseconds (every strip triangle shades
  // every 4×4 block it touches).
  void uploadTopDownGround(const CameraView& view, double mpp) {
    const double spacing = gridSpacingFor(view);
    const std::array<double, 4> key{view.centerX, view.centerY, view.halfHeight, spacing};
    const auto W = static_cast<std::size_t>(fbWidth), H = static_cast<std::size_t>(fbHeight);
    if (!groundValid || key != groundKey) {
      const double fbMpp = mpp / ss;
      const double left = view.centerX - 0.5 * fbWidth * fbMpp, bottom = view.centerY - 0.5 * fbHeight * fbMpp;
      const double linesX = view.halfHeight * 2.0 * options.width / options.height / spacing;
      const bool drawGrid = linesX <= 4000.0 && 2.0 * view.halfHeight / spacing <= 4000.0;
      if (drawGrid) {
        gridCoverage(left, fbMpp, fbWidth, spacing, columnCover, columnMajor);
        gridCoverage(bottom, fbMpp, fbHeight, spacing, rowCover, rowMajor);
      } else {  // a spacing this fine is invisible anyway
        columnCover.assign(W, 0.0f);
        rowCover.assign(H, 0.0f);
        columnMajor.assign(W, 0);
        rowMajor.assign(H, 0);
      }
      const Rgb& g = options.ground;
      const Rgb& mi = options.gridMinor;
      const Rgb& ma = options.gridMajor;
      // One pixel: the ground, then blended over it minor vertical, minor horizontal, major
      // vertical and major horizontal line coverage (the order strips would be drawn in).
      auto shade = [&](float cx, bool mx, float cy, bool my) {
        const float ground[3] = {g.r, g.g, g.b}, minor[3] = {mi.r, mi.g, mi.b}, majorC[3] = {ma.r, ma.g, ma.b};
        std::uint8_t bytes[4] = {0, 0, 0, 255};
        for (int j = 0; j < 3; ++j) {
          float c = ground[j];
          if (!mx) c += (minor[j] - c) * cx;
          if (!my) c += (minor[j] - c) * cy;
          if (mx) c += (majorC[j] - c) * cx;
          if (my) c += (majorC[j] - c) * cy;
          bytes[j] = static_cast<std::uint8_t>(std::clamp(c, 0.0f, 1.0f) * 255.0f + 0.5f);
        }
        std::uint32_t rgba = 0;
        std::memcpy(&rgba, bytes, 4);
        return rgba;
      };
      lineColumns.clear();
      for (std::size_t x = 0; x < W; ++x)
        if (columnCover[x] > 0.0f) lineColumns.push_back(x);
      groundImage.resize(W * H);
      std::uint32_t* plain = nullptr;  // rows without a horizontal line are all the same
      for (std::size_t y = 0; y < H; ++y) {
        std::uint32_t* row = groundImage.data() + y * W;
        if (rowCover[y] == 0.0f && plain != nullptr) {
          std::memcpy(row, plain, W * sizeof(std::uint32_t));
          continue;
        }
        std::fill(row, row + W, shade(0.0f, false, rowCover[y], rowMajor[y] != 0));
        for (std::size_t x : lineColumns) row[x] = shade(columnCover[x], columnMajor[x] != 0, rowCover[y], rowMajor[y] != 0);
        if (rowCover[y] == 0.0f) plain = row;
      }
      groundKey = key;
      groundValid = true;
    }
    gl.BindTexture(GL_TEXTURE_2D, drawTexture);
    gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
    gl.TexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, fbWidth, fbHeight, GL_RGBA, GL_UNSIGNED_BYTE, groundImage.data());
  }

  // MSAA: the uploaded ground replaces every sample of the multisampled frame (texel-exact copy).
  void copyGroundIntoMultisampled() {
    const auto w = static_cast<float>(fbWidth), h = static_cast<float>(fbHeight);
    compositeScratch.assign({0.0f, 0.0f, w, 0.0f, w, h, 0.0f, 0.0f, w, h, 0.0f, h});
    gl.UseProgram(compositeProgram);
    gl.Uniform2f(loc(compositeProgram, "uSize"), w, h);
    gl.Uniform1i(loc(compositeProgram, "uLayer"), 0);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, drawTexture);
    gl.BindVertexArray(compositeVao);
    refill(GL_ARRAY_BUFFER, compositeVertices, compositeScratch.data(), compositeScratch.size() * sizeof(float));
    gl.Disable(GL_BLEND);
    gl.DrawArrays(GL_TRIANGLES, 0, 6);
    gl.Enable(GL_BLEND);
  }

  void buildOverlays(const SceneSnapshot& scene, double mpp) {
    overlay.clear();
    overlay.setFeather(mpp / ss);  // one framebuffer pixel
    const double px = mpp * ui;  // one layout pixel on the ground, m
    const double minStep = 0.25 * mpp;  // simplification tolerance: a quarter pixel
    if (scene.leaderPath.points.size() > 1) {
      overlay.ribbon(detail::decimate(scene.leaderPath.points, minStep), 3.5 * px, scene.leaderPath.colour, 0.13f,
                     0.13f);
    }
    for (const Polyline& trail : scene.trails) {
      overlay.ribbon(detail::decimate(trail.points, minStep), 1.1 * px, trail.colour, 0.05f, 0.80f);
    }
    for (const Polyline& curve : scene.plannedCurves) {
      overlay.dashed(detail::decimate(curve.points, minStep), 1.1 * px, withAlpha(curve.colour, 0.95f), 7.0 * px,
                     5.0 * px);
    }
    for (const VehicleDraw& v : scene.vehicles) {
      if (!finitePose(v.x, v.y, v.theta)) continue;
      const double r = 0.62 * std::max(v.length, v.width) * vehicleScale(v, mpp) + 3.0 * px;
      if (v.leader) {
        const Rgb gold{0.98f, 0.74f, 0.10f};
        overlay.disc(v.x, v.y, r, withAlpha(gold, 0.10f), withAlpha(gold, 0.22f));
        overlay.ring(v.x, v.y, r, 1.25 * px, withAlpha(gold, 0.95f));
      }
      if (v.inContact) {
        const Rgb red = contactColour();
        const double rc = r + (v.leader ? 4.0 * px : 0.0);
        overlay.disc(v.x, v.y, rc, withAlpha(red, 0.18f), withAlpha(red, 0.30f));
        overlay.ring(v.x, v.y, rc, 1.6 * px, withAlpha(red, 1.0f));
      }
    }
  }

  void drawOverlays(const std::array<float, 16>& vp) {
    if (overlay.indexCount() == 0) return;
    gl.UseProgram(overlayProgram);
    gl.UniformMatrix4fv(loc(overlayProgram, "uViewProj"), 1, GL_FALSE, vp.data());
    gl.BindVertexArray(overlayVao);
    refill(GL_ARRAY_BUFFER, overlayVertices, overlay.vertices().data(), overlay.vertices().size() * sizeof(float));
    refill(GL_ELEMENT_ARRAY_BUFFER, overlayIndices, overlay.indices().data(),
           overlay.indices().size() * sizeof(std::uint32_t));
    gl.DrawElements(GL_TRIANGLES, overlay.indexCount(), GL_UNSIGNED_INT, nullptr);
  }

  void drawVehicles(const SceneSnapshot& scene, const CameraView& view, const std::array<float, 16>& vp,
                    double mpp) {
    if (scene.vehicles.empty() && scene.slots.empty()) return;
    IndexRange ghosts, shadows, lit;
    buildVehicles(scene, mpp, ghosts, shadows, lit);

    auto vpLayer = vp;
    if (layered) {
      layerBoxesFor(scene, vp, mpp);
      if (layerBoxes.empty()) return;
      compositeScratch.clear();
      for (const PixelBox& b : layerBoxes) {
        const auto x0 = static_cast<float>(b.x0), y0 = static_cast<float>(b.y0);
        const auto x1 = static_cast<float>(b.x1), y1 = static_cast<float>(b.y1);
        compositeScratch.insert(compositeScratch.end(), {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1});
      }
      gl.BindVertexArray(compositeVao);
      refill(GL_ARRAY_BUFFER, compositeVertices, compositeScratch.data(), compositeScratch.size() * sizeof(float));
      gl.BindFramebuffer(GL_FRAMEBUFFER, layerFbo);
      gl.Viewport(0, 0, 2 * options.width, 2 * options.height);
      // Clear only the boxes that will be composited, with one draw: transparent colour, far
      // depth, stencil 0 (a scissored glClear per box costs far more under llvmpipe).
      gl.UseProgram(layerClearProgram);
      gl.Uniform2f(loc(layerClearProgram, "uSize"), static_cast<float>(options.width),
                   static_cast<float>(options.height));
      gl.Disable(GL_BLEND);
      gl.Enable(GL_DEPTH_TEST);
      gl.DepthFunc(GL_ALWAYS);
      gl.DepthMask(GL_TRUE);
      gl.Enable(GL_STENCIL_TEST);
      gl.StencilMask(0xFF);
      gl.StencilFunc(GL_ALWAYS, 0, 0xFF);
      gl.StencilOp(GL_REPLACE, GL_REPLACE, GL_REPLACE);
      gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(compositeScratch.size() / 2));
      gl.Disable(GL_STENCIL_TEST);
      gl.Disable(GL_DEPTH_TEST);
      gl.DepthMask(GL_FALSE);
      gl.Enable(GL_BLEND);
    }

    gl.UseProgram(meshProgram);
    gl.BindVertexArray(meshVao);
    refill(GL_ARRAY_BUFFER, meshVertices, meshScratch.data(), meshScratch.size() * sizeof(float));
    refill(GL_ELEMENT_ARRAY_BUFFER, meshIndices, meshIndexScratch.data(), meshIndexScratch.size() * sizeof(std::uint32_t));
    gl.UniformMatrix4fv(loc(meshProgram, "uViewProj"), 1, GL_FALSE, vpLayer.data());
    gl.Uniform3f(loc(meshProgram, "uLightDir"), static_cast<float>(kLightDir[0]), static_cast<float>(kLightDir[1]),
                 static_cast<float>(kLightDir[2]));
    const auto eye = view.eye();
    gl.Uniform3f(loc(meshProgram, "uEye"), static_cast<float>(eye[0]), static_cast<float>(eye[1]),
                 static_cast<float>(eye[2]));
    const GLint uPass = loc(meshProgram, "uPass");

    // Flattened passes on the ground. A stencil bit per pass lets each pixel be blended once,
    // however many faces of a silhouette overlap there. (Blending straight-alpha colours onto
    // the cleared layer leaves premultiplied colour in it, as the composite expects.)
    // Meshes are closed with outward (counter-clockwise) faces, and every camera looks down on
    // the ground. So the lit pass needs only the faces towards the camera, and the shadow pass
    // only the faces towards the light: those project onto the ground counter-clockwise seen
    // from above and cover the whole shadow. Culling the rest halves llvmpipe's triangle work.
    gl.Enable(GL_CULL_FACE);
    gl.CullFace(GL_BACK);
    gl.Enable(GL_STENCIL_TEST);
    gl.StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    gl.Uniform1i(uPass, 1);  // slot ghosts: each follower's silhouette, translucent
    gl.StencilMask(0x01);
    gl.StencilFunc(GL_NOTEQUAL, 0x01, 0x01);
    if (ghosts.count > 0) drawRange(ghosts);
    if (shadows.count > 0) {
      gl.StencilMask(0x02);  // planar shadows along the key light (their colour is in the vertices)
      gl.StencilFunc(GL_NOTEQUAL, 0x02, 0x02);
      drawRange(shadows);
    }
    gl.StencilMask(0xFF);  // glClear honours the mask: the next frame must clear every bit
    gl.Disable(GL_STENCIL_TEST);

    gl.Uniform1i(uPass, 0);
    gl.Enable(GL_DEPTH_TEST);
    gl.DepthFunc(GL_LESS);
    gl.DepthMask(GL_TRUE);
    gl.Disable(GL_BLEND);
    if (lit.count > 0) drawRange(lit);
    gl.Disable(GL_DEPTH_TEST);
    gl.DepthMask(GL_FALSE);
    gl.Disable(GL_CULL_FACE);
    gl.Enable(GL_BLEND);
    if (layered) composite();
  }

  // Screen boxes (final pixels, GL orientation) of everything the mesh layer will hold:
  // vehicles with their shadows, and slot ghosts.
  void layerBoxesFor(const SceneSnapshot& scene, const std::array<float, 16>& vp, double mpp) {
    layerBoxes.clear();
    const int W = options.width, H = options.height;
    auto boxOf = [&](const std::vector<std::array<double, 3>>& points) {
      double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
      for (const auto& p : points) {
        double clip[4];
        for (int r = 0; r < 4; ++r) clip[r] = vp[r] * p[0] + vp[4 + r] * p[1] + vp[8 + r] * p[2] + vp[12 + r];
        if (!(clip[3] > 1e-9)) {  // behind an oblique camera: take the whole image
          layerBoxes.push_back({0, 0, W, H});
          return;
        }
        const double px = (clip[0] / clip[3] * 0.5 + 0.5) * W, py = (clip[1] / clip[3] * 0.5 + 0.5) * H;
        x0 = std::min(x0, px);
        y0 = std::min(y0, py);
        x1 = std::max(x1, px);
        y1 = std::max(y1, py);
      }
      // Clamp before converting: far-off or non-finite points must not overflow an int.
      auto px = [](double v, int hi) { return std::isfinite(v) ? std::clamp(v, -4.0, hi + 4.0) : -4.0; };
      const PixelBox b{std::max(0, static_cast<int>(std::floor(px(x0, W))) - 2),
                       std::max(0, static_cast<int>(std::floor(px(y0, H))) - 2),
                       std::min(W, static_cast<int>(std::ceil(px(x1, W))) + 2),
                       std::min(H, static_cast<int>(std::ceil(px(y1, H))) + 2)};
      if (b.x1 > b.x0 && b.y1 > b.y0) layerBoxes.push_back(b);
    };
    std::vector<std::array<double, 3>> corners;
    auto addBox = [&](VehicleKind kind, double x, double y, double theta, double length, double width, double scale,
                      bool flat, bool shadow) {
      const MeshGpu& m = meshes[kind == VehicleKind::kAircraft ? 0 : 1];
      const double hl = 0.5 * length * scale, hw = 0.5 * width * scale;
      const double z0 = flat ? 0.0 : (kind == VehicleKind::kAircraft ? options.aircraftAltitude * length * scale : 0.0);
      const double z1 = flat ? 0.0 : z0 + m.height * length * scale / m.length;
      const double c = std::cos(theta), s = std::sin(theta);
      corners.clear();
      for (double u : {-hl, hl})
        for (double v : {-hw, hw})
          for (double z : {z0, z1}) {
            const double wx = x + c * u - s * v, wy = y + s * u + c * v;
            corners.push_back({wx, wy, z});
            if (shadow) corners.push_back({wx - kLightDir[0] / kLightDir[2] * z, wy - kLightDir[1] / kLightDir[2] * z, 0.0});
          }
      boxOf(corners);
    };
    for (const VehicleDraw& v : scene.vehicles) {
      if (!finitePose(v.x, v.y, v.theta)) continue;
      addBox(v.kind, v.x, v.y, v.theta, v.length, v.width, vehicleScale(v, mpp), false, options.drawShadows);
    }
    for (const SlotGhost& g : scene.slots) {
      if (!finitePose(g.x, g.y, g.theta)) continue;
      VehicleDraw sized;
      sized.length = g.length;
      addBox(g.kind, g.x, g.y, g.theta, g.length, g.width, vehicleScale(sized, mpp), true, false);
    }
    layerBoxes = detail::disjointBoxes(layerBoxes);
  }

  // Blends the layer's boxes over the frame (they are disjoint: each pixel once). The box
  // vertices are still in compositeVertices from the layer clear.
  void composite() {
    gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo);
    gl.Viewport(0, 0, fbWidth, fbHeight);
    gl.UseProgram(compositeProgram);
    gl.Uniform2f(loc(compositeProgram, "uSize"), static_cast<float>(options.width), static_cast<float>(options.height));
    gl.Uniform1i(loc(compositeProgram, "uLayer"), 0);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, layerColour);
    gl.BindVertexArray(compositeVao);
    gl.BlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(compositeScratch.size() / 2));
    gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
  }

  void buildHud(const SceneSnapshot& scene, const CameraView& view, double mpp) {
    hud->clear();
    const auto L = static_cast<float>(ui * ss);  // one layout pixel in framebuffer pixels
    const Rgba panel{0.09f, 0.10f, 0.12f, 0.80f}, textColour{0.96f, 0.96f, 0.95f, 1.0f};
    const Rgba dim{0.72f, 0.75f, 0.78f, 1.0f};

    // Vehicle labels, beside each vehicle (only for small teams, else they clutter).
    if (static_cast<int>(scene.vehicles.size()) <= options.maxLabels) {
      for (const VehicleDraw& v : scene.vehicles) {
        if (v.label.empty() || !finitePose(v.x, v.y, v.theta)) continue;
        // Label beside the top of the vehicle as drawn (aircraft fly above their ground point).
        const MeshGpu& m = meshes[v.kind == VehicleKind::kAircraft ? 0 : 1];
        const double scale = vehicleScale(v, mpp);
        const double top = (v.kind == VehicleKind::kAircraft ? options.aircraftAltitude * v.length * scale : 0.0) +
                           m.height * v.length * scale / m.length;
        const Point2 p = view.worldToPixel(v.x, v.y, top, options.width, options.height);
        const double r = 0.5 * std::max(v.length, v.width) * vehicleScale(v, mpp) / mpp;
        const float x = static_cast<float>((p.x + 0.55 * r) * ss) + 4.0f * L;
        const float base = static_cast<float>((p.y - 0.55 * r) * ss) - 4.0f * L;
        const float w = font->measure(kFontSmall, v.label);
        const float a = font->ascent(kFontSmall), d = font->descent(kFontSmall);
        hud->roundedRect(x - 3.0f * L, base - a - 1.0f * L, x + w + 3.0f * L, base + d + 1.0f * L, 3.0f * L,
                         {1.0f, 1.0f, 1.0f, 0.78f});
        hud->text(kFontSmall, v.label, std::round(x), std::round(base), {0.12f, 0.13f, 0.15f, 1.0f});
      }
    }

    if (options.drawHud) {
      struct Line {
        int size;
        std::string text;
        Rgba colour;
      };
      std::vector<Line> lines;
      char buffer[160];
      if (!scene.title.empty()) lines.push_back({kFontTitle, scene.title, textColour});
      std::snprintf(buffer, sizeof buffer, "t = %.2f s", scene.time);
      lines.push_back({kFontBody, buffer, textColour});
      if (!scene.formation.empty()) lines.push_back({kFontBody, "formation: " + scene.formation, textColour});
      if (std::isfinite(scene.maxError)) {
        std::snprintf(buffer, sizeof buffer, "max error: %.3f m", scene.maxError);
        lines.push_back({kFontBody, buffer, textColour});
      }
      if (scene.contacts >= 0) {
        std::snprintf(buffer, sizeof buffer, "contacts: %d", scene.contacts);
        const Rgb red = contactColour();
        lines.push_back({kFontBody, buffer, scene.contacts > 0 ? Rgba{1.0f, 0.45f, 0.45f, 1.0f} : textColour});
        (void)red;
      }
      for (const std::string& extra : scene.hudLines) lines.push_back({kFontBody, extra, dim});
      const float margin = 12.0f * L, pad = 9.0f * L;
      float width = 0.0f, height = 0.0f;
      for (const Line& line : lines) {
        width = std::max(width, font->measure(line.size, line.text));
        height += (font->ascent(line.size) + font->descent(line.size)) * 1.18f;
      }
      hud->roundedRect(margin, margin, margin + width + 2 * pad, margin + height + 2 * pad - 3.0f * L, 7.0f * L, panel);
      float y = margin + pad;
      for (const Line& line : lines) {
        const float a = font->ascent(line.size), d = font->descent(line.size);
        hud->text(line.size, line.text, margin + pad, std::round(y + a), line.colour);
        y += (a + d) * 1.18f;
      }
    }

    if (options.drawScaleBar) {
      const double target = 150.0 * ui;  // final pixels
      const double metres = niceNearest(target * mpp);
      const auto bar = static_cast<float>(metres / mpp * ss);
      std::string label = formatMetres(metres);
      std::string note = "grid " + formatMetres(gridSpacingFor(view));
      if (view.style == ViewStyle::kOblique) note += ", at centre";
      const float margin = 12.0f * L, pad = 8.0f * L, barH = 6.0f * L;
      const float a = font->ascent(kFontBody), d = font->descent(kFontBody);
      const float noteW = font->measure(kFontSmall, note);
      const float x0 = margin, y1 = static_cast<float>(fbHeight) - margin;
      const float width = std::max(bar, font->measure(kFontBody, label) + 8.0f * L + noteW);
      const float top = y1 - 2 * pad - barH - 4.0f * L - (a + d);
      hud->roundedRect(x0, top, x0 + width + 2 * pad, y1, 6.0f * L, {1.0f, 1.0f, 1.0f, 0.80f});
      const float bx = x0 + pad, by = y1 - pad - barH;
      const Rgba dark{0.13f, 0.14f, 0.16f, 1.0f}, light{1.0f, 1.0f, 1.0f, 1.0f};
      hud->rect(bx - 1.0f * L, by - 1.0f * L, bx + bar + 1.0f * L, by + barH + 1.0f * L, dark);
      for (int k = 0; k < 4; ++k) {
        hud->rect(bx + bar * k / 4.0f, by, bx + bar * (k + 1) / 4.0f, by + barH, k % 2 == 0 ? dark : light);
      }
      const float base = std::round(by - 4.0f * L - d);
      const float after = hud->text(kFontBody, label, bx, base, dark);
      hud->text(kFontSmall, note, std::max(after + 8.0f * L, bx + bar - noteW), base,
                {0.30f, 0.32f, 0.35f, 1.0f});
    }
  }

  void drawHud() {
    if (hud->vertexCount() == 0) return;
    gl.UseProgram(hudProgram);
    gl.Uniform2f(loc(hudProgram, "uScreen"), static_cast<float>(fbWidth), static_cast<float>(fbHeight));
    gl.Uniform1i(loc(hudProgram, "uAtlas"), 0);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, atlas);
    gl.BindVertexArray(hudVao);
    refill(GL_ARRAY_BUFFER, hudVertices, hud->vertices().data(), hud->vertices().size() * sizeof(float));
    gl.DrawArrays(GL_TRIANGLES, 0, hud->vertexCount());
  }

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
    Scope scope(*context);
    const double mpp = view.metresPerPixel(options.height);
    const auto vp = view.viewProjection(options.width, options.height);

    gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo);
    gl.Viewport(0, 0, fbWidth, fbHeight);
    const bool topDown = view.style == ViewStyle::kTopDown;
    // Depth and stencil of the frame serve meshes drawn into it (not the layered mode's).
    GLbitfield clearBits = layered ? 0 : GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT;
    if (topDown) {
      uploadTopDownGround(view, mpp);
    } else {
      clearBits |= GL_COLOR_BUFFER_BIT;
    }
    const Rgb clear = topDown ? options.ground : options.sky;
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

    if (!topDown) drawGround(view, vp);
    if (topDown && samples > 0) copyGroundIntoMultisampled();
    buildOverlays(scene, mpp);
    drawOverlays(vp);
    drawVehicles(scene, view, vp, mpp);
    buildHud(scene, view, mpp);
    drawHud();

    GLuint readFbo = drawFbo;
    if (resolveFbo != 0) {
      gl.BindFramebuffer(GL_READ_FRAMEBUFFER, drawFbo);
      gl.BindFramebuffer(GL_DRAW_FRAMEBUFFER, resolveFbo);
      gl.BlitFramebuffer(0, 0, fbWidth, fbHeight, 0, 0, options.width, options.height, GL_COLOR_BUFFER_BIT,
                         ss > 1 ? GL_LINEAR : GL_NEAREST);
      readFbo = resolveFbo;
    }
    gl.BindFramebuffer(GL_READ_FRAMEBUFFER, readFbo);
    gl.ReadBuffer(GL_COLOR_ATTACHMENT0);
    gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
    out.resize(options.width, options.height);
    // GL rows run bottom-up; images run top-down. RGBA bytes from an RGBA8 buffer are
    // llvmpipe's plain-copy path; Mesa's pack-invert flips rows while copying them.
    if (packInvert) {
      gl.PixelStorei(kPackInvertMesa, GL_TRUE);
      gl.ReadPixels(0, 0, options.width, options.height, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
      gl.PixelStorei(kPackInvertMesa, GL_FALSE);
      gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
      checkError("rendering a frame");
      return;
    }
    const std::size_t rowBytes = static_cast<std::size_t>(options.width) * 4u;
    readback.resize(rowBytes * static_cast<std::size_t>(options.height));
    gl.ReadPixels(0, 0, options.width, options.height, GL_RGBA, GL_UNSIGNED_BYTE, readback.data());
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    checkError("rendering a frame");
    for (int y = 0; y < options.height; ++y) {
      std::memcpy(out.rgba.data() + static_cast<std::size_t>(y) * rowBytes,
                  readback.data() + static_cast<std::size_t>(options.height - 1 - y) * rowBytes, rowBytes);
    }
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

const RendererOptions& Renderer::options() const { return impl_->options; }

std::string Renderer::glDescription() const { return impl_->context->description() + ", " + impl_->rendererName; }

double Renderer::gridSpacing(const CameraView& view) const { return impl_->gridSpacingFor(view); }

}  // namespace formations::render
