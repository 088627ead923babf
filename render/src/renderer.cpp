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
#include <filesystem>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <string>
#include <vector>

namespace formations::render {

std::string defaultMeshDir() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("FORMATIONS_ASSETS_DIR"); env != nullptr && *env != '\0') {
    candidates.push_back(std::string(env) + "/meshes");
  }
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
  struct MeshGpu {
    GLuint shadedVao = 0, flatVao = 0, footprintVao = 0;
    GLuint vertices = 0, indices = 0, positions = 0, solid = 0, footprint = 0;
    int indexCount = 0, solidCount = 0, footprintCount = 0;
    float length = 1.0f, width = 1.0f, height = 1.0f;
  };
  // A GL buffer refilled every frame; it only grows, so steady state allocates nothing.
  struct Stream {
    GLuint buffer = 0;
    std::size_t capacity = 0;
  };
  static constexpr int kInstanceFloats = 16;  // pose (4), scale (4), colour (4), emissive (4)

  RendererOptions options;
  std::unique_ptr<GlContext> context;
  detail::GlApi gl;
  std::string rendererName;
  std::unique_ptr<detail::FontAtlas> font;
  double ui = 1.0;    // HUD scale, final pixels per layout pixel
  int ss = 1;         // supersampling factor of the whole frame
  int samples = 0;    // MSAA samples of the drawing framebuffer (0: single-sampled)
  bool layered = false;  // meshes go through the 2×2 supersampled layer
  int fbWidth = 0, fbHeight = 0;

  GLuint drawFbo = 0, drawColour = 0, drawDepth = 0;
  GLuint resolveFbo = 0, resolveColour = 0;
  GLuint layerFbo = 0, layerColour = 0, layerDepth = 0;
  GLuint meshProgram = 0, groundProgram = 0, overlayProgram = 0, hudProgram = 0, compositeProgram = 0;
  MeshGpu meshes[2];
  Stream vehicleInstances[2], ghostInstances[2];
  Stream overlayVertices, overlayIndices, hudVertices;
  Stream compositeVertices;
  GLuint groundVao = 0, groundVbo = 0, overlayVao = 0, hudVao = 0, compositeVao = 0, atlas = 0;
  std::vector<float> instanceScratch[2], ghostScratch[2], compositeScratch;
  struct PixelBox {
    int x0, y0, x1, y1;  // GL pixel coordinates of the final image (y up), half-open
  };
  std::vector<PixelBox> layerBoxes;

  detail::OverlayBuilder overlay;
  std::unique_ptr<detail::HudBuilder> hud;
  std::vector<std::uint8_t> readback;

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
    upload(0, aircraft);
    upload(1, car);
    createStreams();
    checkError("renderer setup");
  }

  ~Impl() {
    if (!context) return;
    try {
      Scope scope(*context);
      for (MeshGpu& m : meshes) {
        const GLuint buffers[] = {m.vertices, m.indices, m.positions, m.solid, m.footprint};
        gl.DeleteBuffers(5, buffers);
        const GLuint arrays[] = {m.shadedVao, m.flatVao, m.footprintVao};
        gl.DeleteVertexArrays(3, arrays);
      }
      for (Stream* st : {&vehicleInstances[0], &vehicleInstances[1], &ghostInstances[0], &ghostInstances[1],
                         &overlayVertices, &overlayIndices, &hudVertices, &compositeVertices}) {
        gl.DeleteBuffers(1, &st->buffer);
      }
      gl.DeleteBuffers(1, &groundVbo);
      const GLuint arrays[] = {groundVao, overlayVao, hudVao, compositeVao};
      gl.DeleteVertexArrays(4, arrays);
      const GLuint textures[] = {atlas, layerColour};
      gl.DeleteTextures(2, textures);
      for (GLuint p : {meshProgram, groundProgram, overlayProgram, hudProgram, compositeProgram}) gl.DeleteProgram(p);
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
    gl.BindRenderbuffer(GL_RENDERBUFFER, drawColour);
    if (samples > 0) {
      gl.RenderbufferStorageMultisample(GL_RENDERBUFFER, samples, GL_RGBA8, fbWidth, fbHeight);
    } else {
      gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, fbWidth, fbHeight);
    }
    gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, drawColour);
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

  GLuint staticBuffer(GLenum target, const void* data, std::size_t bytes) {
    GLuint buffer = 0;
    gl.GenBuffers(1, &buffer);
    gl.BindBuffer(target, buffer);
    gl.BufferData(target, static_cast<GLsizeiptr>(bytes), data, GL_STATIC_DRAW);
    return buffer;
  }

  // Per-instance attributes 4…7 from `instances` (bound to the current vertex array).
  void instanceAttributes(GLuint instances) {
    gl.BindBuffer(GL_ARRAY_BUFFER, instances);
    for (GLuint i = 0; i < 4; ++i) {
      gl.EnableVertexAttribArray(4 + i);
      gl.VertexAttribPointer(4 + i, 4, GL_FLOAT, GL_FALSE, kInstanceFloats * sizeof(float),
                             reinterpret_cast<const void*>(4 * i * sizeof(float)));
      gl.VertexAttribDivisor(4 + i, 1);
    }
  }

  void upload(int kind, const detail::MeshData& mesh) {
    MeshGpu& gpu = meshes[kind];
    for (Stream* st : {&vehicleInstances[kind], &ghostInstances[kind]}) gl.GenBuffers(1, &st->buffer);
    // Lit mesh: interleaved position, normal, colour, tint.
    gl.GenVertexArrays(1, &gpu.shadedVao);
    gl.BindVertexArray(gpu.shadedVao);
    gpu.vertices = staticBuffer(GL_ARRAY_BUFFER, mesh.vertices.data(), mesh.vertices.size() * sizeof(float));
    const GLsizei stride = detail::MeshData::kFloatsPerVertex * sizeof(float);
    const int sizes[] = {3, 3, 3, 1};
    std::size_t offset = 0;
    for (GLuint i = 0; i < 4; ++i) {
      gl.EnableVertexAttribArray(i);
      gl.VertexAttribPointer(i, sizes[i], GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offset));
      offset += static_cast<std::size_t>(sizes[i]) * sizeof(float);
    }
    gpu.indices = staticBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.indices.data(), mesh.indices.size() * sizeof(std::uint32_t));
    instanceAttributes(vehicleInstances[kind].buffer);
    // Flattened passes need positions only: far fewer vertices to shade.
    gpu.positions = staticBuffer(GL_ARRAY_BUFFER, mesh.positions.data(), mesh.positions.size() * sizeof(float));
    gl.GenVertexArrays(1, &gpu.flatVao);
    gl.BindVertexArray(gpu.flatVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, gpu.positions);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    gpu.solid = staticBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.solid.data(), mesh.solid.size() * sizeof(std::uint32_t));
    instanceAttributes(vehicleInstances[kind].buffer);
    gl.GenVertexArrays(1, &gpu.footprintVao);
    gl.BindVertexArray(gpu.footprintVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, gpu.positions);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
    gpu.footprint =
        staticBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh.footprint.data(), mesh.footprint.size() * sizeof(std::uint32_t));
    instanceAttributes(ghostInstances[kind].buffer);
    gl.BindVertexArray(0);
    gpu.indexCount = static_cast<int>(mesh.indices.size());
    gpu.solidCount = static_cast<int>(mesh.solid.size());
    gpu.footprintCount = static_cast<int>(mesh.footprint.size());
    gpu.length = mesh.length;
    gpu.width = mesh.width;
    gpu.height = mesh.height;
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

  void createStreams() {
    // Ground: one quad, scaled and placed by uniforms.
    const float corners[] = {-1, -1, 1, -1, -1, 1, 1, 1};
    gl.GenVertexArrays(1, &groundVao);
    gl.GenBuffers(1, &groundVbo);
    gl.BindVertexArray(groundVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, groundVbo);
    gl.BufferData(GL_ARRAY_BUFFER, sizeof corners, corners, GL_STATIC_DRAW);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);

    gl.GenVertexArrays(1, &overlayVao);
    gl.GenBuffers(1, &overlayVertices.buffer);
    gl.GenBuffers(1, &overlayIndices.buffer);
    gl.BindVertexArray(overlayVao);
    gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, overlayIndices.buffer);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlayVertices.buffer);
    const GLsizei os = detail::OverlayBuilder::kFloatsPerVertex * sizeof(float);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, os, nullptr);
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, os, reinterpret_cast<const void*>(3 * sizeof(float)));

    gl.GenVertexArrays(1, &hudVao);
    gl.GenBuffers(1, &hudVertices.buffer);
    gl.BindVertexArray(hudVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, hudVertices.buffer);
    const GLsizei hs = detail::HudBuilder::kFloatsPerVertex * sizeof(float);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, hs, nullptr);
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, hs, reinterpret_cast<const void*>(2 * sizeof(float)));
    gl.EnableVertexAttribArray(2);
    gl.VertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, hs, reinterpret_cast<const void*>(4 * sizeof(float)));
    gl.GenVertexArrays(1, &compositeVao);
    gl.GenBuffers(1, &compositeVertices.buffer);
    gl.BindVertexArray(compositeVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, compositeVertices.buffer);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 2 * sizeof(float), nullptr);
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

  // Instance attributes of a vehicle mesh at (x, y, θ) with drawn size length × width.
  void appendInstance(std::vector<float>& out, VehicleKind kind, double x, double y, double theta, double length,
                      double width, double scale, const Rgb& colour, float alpha, bool contact) const {
    const MeshGpu& m = meshes[kind == VehicleKind::kAircraft ? 0 : 1];
    const double sx = length * scale / m.length, sy = width * scale / m.width;
    const double z = kind == VehicleKind::kAircraft ? options.aircraftAltitude * length * scale : 0.0;
    const float emissive = contact ? 0.30f : 0.0f;
    out.insert(out.end(), {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z),
                           static_cast<float>(theta), static_cast<float>(sx), static_cast<float>(sy),
                           static_cast<float>(sx), 1.0f, colour.r, colour.g, colour.b, alpha, emissive, 0.0f, 0.0f,
                           0.0f});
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

  // Top-down grid as thin rectangles: only line pixels are shaded (a full-screen grid shader
  // costs more than the whole scene under llvmpipe).
  void buildGrid(const CameraView& view, double mpp) {
    const double spacing = gridSpacingFor(view);
    const double hh = view.halfHeight + 2.0 * mpp;
    const double hw = view.halfHeight * options.width / options.height + 2.0 * mpp;
    const auto k0x = static_cast<long long>(std::floor((view.centerX - hw) / spacing));
    const auto k1x = static_cast<long long>(std::ceil((view.centerX + hw) / spacing));
    const auto k0y = static_cast<long long>(std::floor((view.centerY - hh) / spacing));
    const auto k1y = static_cast<long long>(std::ceil((view.centerY + hh) / spacing));
    if (k1x - k0x > 4000 || k1y - k0y > 4000) return;  // a spacing this fine is invisible anyway
    for (int major = 0; major < 2; ++major) {
      // At least a pixel wide: thinner anti-aliased lines fade out on small images.
      const double hwLine = 0.5 * std::max(1.0, (major ? 1.6 : 1.0) * ui) * mpp;
      const Rgb& colour = major ? options.gridMajor : options.gridMinor;
      for (long long k = k0x; k <= k1x; ++k) {
        if ((k % 5 == 0) != (major == 1)) continue;
        const double x = static_cast<double>(k) * spacing;
        overlay.ribbon({{x, view.centerY - hh}, {x, view.centerY + hh}}, hwLine, colour, 1.0f, 1.0f);
      }
      for (long long k = k0y; k <= k1y; ++k) {
        if ((k % 5 == 0) != (major == 1)) continue;
        const double y = static_cast<double>(k) * spacing;
        overlay.ribbon({{view.centerX - hw, y}, {view.centerX + hw, y}}, hwLine, colour, 1.0f, 1.0f);
      }
    }
  }

  void buildOverlays(const SceneSnapshot& scene, const CameraView& view, double mpp) {
    overlay.clear();
    overlay.setFeather(mpp / ss);  // one framebuffer pixel
    if (view.style == ViewStyle::kTopDown) buildGrid(view, mpp);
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
    for (int k = 0; k < 2; ++k) {
      instanceScratch[k].clear();
      ghostScratch[k].clear();
    }
    for (const VehicleDraw& v : scene.vehicles) {
      if (!finitePose(v.x, v.y, v.theta)) continue;
      const int k = v.kind == VehicleKind::kAircraft ? 0 : 1;
      appendInstance(instanceScratch[k], v.kind, v.x, v.y, v.theta, v.length, v.width, vehicleScale(v, mpp), v.colour,
                     1.0f, v.inContact);
    }
    for (const SlotGhost& g : scene.slots) {
      if (!finitePose(g.x, g.y, g.theta)) continue;
      const int k = g.kind == VehicleKind::kAircraft ? 0 : 1;
      VehicleDraw sized;
      sized.length = g.length;
      appendInstance(ghostScratch[k], g.kind, g.x, g.y, g.theta, g.length, g.width, vehicleScale(sized, mpp), g.colour,
                     0.30f, false);
    }
    for (int k = 0; k < 2; ++k) {
      refill(GL_ARRAY_BUFFER, vehicleInstances[k], instanceScratch[k].data(), instanceScratch[k].size() * sizeof(float));
      refill(GL_ARRAY_BUFFER, ghostInstances[k], ghostScratch[k].data(), ghostScratch[k].size() * sizeof(float));
    }
    auto count = [](const std::vector<float>& v) { return static_cast<GLsizei>(v.size() / kInstanceFloats); };

    auto vpLayer = vp;
    if (layered) {
      layerBoxesFor(scene, vp, mpp);
      if (layerBoxes.empty()) return;
      gl.BindFramebuffer(GL_FRAMEBUFFER, layerFbo);
      gl.Viewport(0, 0, 2 * options.width, 2 * options.height);
      // Clear only the boxes that will be composited.
      gl.Enable(GL_SCISSOR_TEST);
      gl.ClearColor(0.0f, 0.0f, 0.0f, 0.0f);
      gl.ClearStencil(0);
      gl.DepthMask(GL_TRUE);
      for (const PixelBox& b : layerBoxes) {
        gl.Scissor(2 * b.x0, 2 * b.y0, 2 * (b.x1 - b.x0), 2 * (b.y1 - b.y0));
        gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
      }
      gl.Disable(GL_SCISSOR_TEST);
      gl.DepthMask(GL_FALSE);
    }

    gl.UseProgram(meshProgram);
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
    gl.Enable(GL_STENCIL_TEST);
    gl.StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    gl.Uniform1i(uPass, 1);  // slot ghosts: each follower's silhouette, translucent
    gl.StencilMask(0x01);
    gl.StencilFunc(GL_NOTEQUAL, 0x01, 0x01);
    for (int k = 0; k < 2; ++k) {
      if (count(ghostScratch[k]) == 0) continue;
      gl.BindVertexArray(meshes[k].footprintVao);
      gl.DrawElementsInstanced(GL_TRIANGLES, meshes[k].footprintCount, GL_UNSIGNED_INT, nullptr, count(ghostScratch[k]));
    }
    if (options.drawShadows) {
      gl.Uniform1i(uPass, 2);  // planar shadows along the key light
      gl.Uniform4f(loc(meshProgram, "uShadowColour"), 0.10f, 0.11f, 0.12f, 0.26f);
      gl.StencilMask(0x02);
      gl.StencilFunc(GL_NOTEQUAL, 0x02, 0x02);
      for (int k = 0; k < 2; ++k) {
        if (count(instanceScratch[k]) == 0) continue;
        gl.BindVertexArray(meshes[k].flatVao);
        gl.DrawElementsInstanced(GL_TRIANGLES, meshes[k].solidCount, GL_UNSIGNED_INT, nullptr, count(instanceScratch[k]));
      }
    }
    gl.StencilMask(0xFF);  // glClear honours the mask: the next frame must clear every bit
    gl.Disable(GL_STENCIL_TEST);

    gl.Uniform1i(uPass, 0);
    gl.Enable(GL_DEPTH_TEST);
    gl.DepthFunc(GL_LESS);
    gl.DepthMask(GL_TRUE);
    gl.Disable(GL_BLEND);
    for (int k = 0; k < 2; ++k) {
      if (count(instanceScratch[k]) == 0) continue;
      gl.BindVertexArray(meshes[k].shadedVao);
      gl.DrawElementsInstanced(GL_TRIANGLES, meshes[k].indexCount, GL_UNSIGNED_INT, nullptr, count(instanceScratch[k]));
    }
    gl.Disable(GL_DEPTH_TEST);
    gl.DepthMask(GL_FALSE);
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
  }

  // Blends the layer's boxes over the frame, each pixel once (stencil bit 4 of the frame).
  void composite() {
    gl.BindFramebuffer(GL_FRAMEBUFFER, drawFbo);
    gl.Viewport(0, 0, fbWidth, fbHeight);
    compositeScratch.clear();
    for (const PixelBox& b : layerBoxes) {
      const auto x0 = static_cast<float>(b.x0), y0 = static_cast<float>(b.y0);
      const auto x1 = static_cast<float>(b.x1), y1 = static_cast<float>(b.y1);
      compositeScratch.insert(compositeScratch.end(), {x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1});
    }
    gl.UseProgram(compositeProgram);
    gl.Uniform2f(loc(compositeProgram, "uSize"), static_cast<float>(options.width), static_cast<float>(options.height));
    gl.Uniform1i(loc(compositeProgram, "uLayer"), 0);
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindTexture(GL_TEXTURE_2D, layerColour);
    gl.BindVertexArray(compositeVao);
    refill(GL_ARRAY_BUFFER, compositeVertices, compositeScratch.data(), compositeScratch.size() * sizeof(float));
    gl.Enable(GL_STENCIL_TEST);
    gl.StencilMask(0x04);
    gl.StencilFunc(GL_NOTEQUAL, 0x04, 0x04);
    gl.StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    gl.BlendFuncSeparate(GL_ONE, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(compositeScratch.size() / 2));
    gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    gl.StencilMask(0xFF);
    gl.Disable(GL_STENCIL_TEST);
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
    const Rgb clear = view.style == ViewStyle::kTopDown ? options.ground : options.sky;
    gl.ClearColor(clear.r, clear.g, clear.b, 1.0f);
    gl.ClearStencil(0);
    gl.DepthMask(GL_TRUE);
    gl.Clear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);
    gl.DepthMask(GL_FALSE);
    gl.Disable(GL_DEPTH_TEST);
    gl.Disable(GL_CULL_FACE);
    gl.Enable(GL_BLEND);
    // Destination alpha stays 1 (opaque output) whatever is blended over it.
    gl.BlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);

    if (view.style == ViewStyle::kOblique) drawGround(view, vp);
    buildOverlays(scene, view, mpp);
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
    const std::size_t rowBytes = static_cast<std::size_t>(options.width) * 4u;
    readback.resize(rowBytes * static_cast<std::size_t>(options.height));
    gl.ReadPixels(0, 0, options.width, options.height, GL_RGBA, GL_UNSIGNED_BYTE, readback.data());
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    checkError("rendering a frame");
    // GL rows run bottom-up; images run top-down.
    out.resize(options.width, options.height);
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
