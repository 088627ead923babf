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
    GLuint vao = 0, vbo = 0;
    int count = 0;
    float length = 1.0f, width = 1.0f, height = 1.0f;
  };

  RendererOptions options;
  std::unique_ptr<GlContext> context;
  detail::GlApi gl;
  std::string rendererName;
  std::unique_ptr<detail::FontAtlas> font;
  double ui = 1.0;    // HUD scale, final pixels per layout pixel
  int ss = 1;         // supersampling factor
  int samples = 0;    // MSAA samples of the drawing framebuffer (0: single-sampled)
  int fbWidth = 0, fbHeight = 0;

  GLuint drawFbo = 0, drawColour = 0, drawDepth = 0;
  GLuint resolveFbo = 0, resolveColour = 0;
  GLuint meshProgram = 0, groundProgram = 0, overlayProgram = 0, hudProgram = 0;
  MeshGpu meshes[2];
  GLuint groundVao = 0, groundVbo = 0, overlayVao = 0, overlayVbo = 0, hudVao = 0, hudVbo = 0, atlas = 0;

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
    upload(meshes[0], aircraft);
    upload(meshes[1], car);
    createStreams();
    checkError("renderer setup");
  }

  ~Impl() {
    if (!context) return;
    try {
      Scope scope(*context);
      for (MeshGpu& m : meshes) {
        gl.DeleteBuffers(1, &m.vbo);
        gl.DeleteVertexArrays(1, &m.vao);
      }
      const GLuint buffers[] = {groundVbo, overlayVbo, hudVbo};
      gl.DeleteBuffers(3, buffers);
      const GLuint arrays[] = {groundVao, overlayVao, hudVao};
      gl.DeleteVertexArrays(3, arrays);
      gl.DeleteTextures(1, &atlas);
      for (GLuint p : {meshProgram, groundProgram, overlayProgram, hudProgram}) gl.DeleteProgram(p);
      const GLuint fbos[] = {drawFbo, resolveFbo};
      gl.DeleteFramebuffers(2, fbos);
      const GLuint rbs[] = {drawColour, drawDepth, resolveColour};
      gl.DeleteRenderbuffers(3, rbs);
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
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  }

  void upload(MeshGpu& gpu, const detail::MeshData& mesh) {
    gl.GenVertexArrays(1, &gpu.vao);
    gl.GenBuffers(1, &gpu.vbo);
    gl.BindVertexArray(gpu.vao);
    gl.BindBuffer(GL_ARRAY_BUFFER, gpu.vbo);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.vertices.size() * sizeof(float)),
                  mesh.vertices.data(), GL_STATIC_DRAW);
    const GLsizei stride = detail::MeshData::kFloatsPerVertex * sizeof(float);
    const int sizes[] = {3, 3, 3, 1};
    std::size_t offset = 0;
    for (GLuint i = 0; i < 4; ++i) {
      gl.EnableVertexAttribArray(i);
      gl.VertexAttribPointer(i, sizes[i], GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(offset));
      offset += static_cast<std::size_t>(sizes[i]) * sizeof(float);
    }
    gpu.count = mesh.vertexCount;
    gpu.length = mesh.length;
    gpu.width = mesh.width;
    gpu.height = mesh.height;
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
    gl.GenBuffers(1, &overlayVbo);
    gl.BindVertexArray(overlayVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlayVbo);
    const GLsizei os = detail::OverlayBuilder::kFloatsPerVertex * sizeof(float);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, os, nullptr);
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 4, GL_FLOAT, GL_FALSE, os, reinterpret_cast<const void*>(3 * sizeof(float)));

    gl.GenVertexArrays(1, &hudVao);
    gl.GenBuffers(1, &hudVbo);
    gl.BindVertexArray(hudVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, hudVbo);
    const GLsizei hs = detail::HudBuilder::kFloatsPerVertex * sizeof(float);
    gl.EnableVertexAttribArray(0);
    gl.VertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, hs, nullptr);
    gl.EnableVertexAttribArray(1);
    gl.VertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, hs, reinterpret_cast<const void*>(2 * sizeof(float)));
    gl.EnableVertexAttribArray(2);
    gl.VertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, hs, reinterpret_cast<const void*>(4 * sizeof(float)));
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

  detail::Mat4 vehicleModel(const VehicleDraw& v, double scale) const {
    const MeshGpu& m = meshes[v.kind == VehicleKind::kAircraft ? 0 : 1];
    const double sx = v.length * scale / m.length, sy = v.width * scale / m.width;
    const double z = v.kind == VehicleKind::kAircraft ? options.aircraftAltitude * v.length * scale : 0.0;
    return detail::poseScale(v.x, v.y, z, v.theta, sx, sy, sx);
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

  void buildOverlays(const SceneSnapshot& scene, double mpp) {
    overlay.clear();
    const double px = mpp * ui;  // one layout pixel on the ground, m
    const double minStep = 0.75 * mpp;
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
    if (overlay.vertexCount() == 0) return;
    gl.UseProgram(overlayProgram);
    gl.UniformMatrix4fv(loc(overlayProgram, "uViewProj"), 1, GL_FALSE, vp.data());
    gl.BindVertexArray(overlayVao);
    gl.BindBuffer(GL_ARRAY_BUFFER, overlayVbo);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(overlay.vertices().size() * sizeof(float)),
                  overlay.vertices().data(), GL_STREAM_DRAW);
    gl.DrawArrays(GL_TRIANGLES, 0, overlay.vertexCount());
  }

  void drawVehicles(const SceneSnapshot& scene, const CameraView& view, const std::array<float, 16>& vp,
                    double mpp) {
    if (scene.vehicles.empty() && scene.slots.empty()) return;
    gl.UseProgram(meshProgram);
    gl.UniformMatrix4fv(loc(meshProgram, "uViewProj"), 1, GL_FALSE, vp.data());
    gl.Uniform3f(loc(meshProgram, "uLightDir"), static_cast<float>(kLightDir[0]), static_cast<float>(kLightDir[1]),
                 static_cast<float>(kLightDir[2]));
    const auto eye = view.eye();
    gl.Uniform3f(loc(meshProgram, "uEye"), static_cast<float>(eye[0]), static_cast<float>(eye[1]),
                 static_cast<float>(eye[2]));
    const GLint uModel = loc(meshProgram, "uModel"), uNormal = loc(meshProgram, "uNormalMatrix");
    const GLint uTint = loc(meshProgram, "uTint"), uEmissive = loc(meshProgram, "uEmissive");
    const GLint uShadow = loc(meshProgram, "uShadowPass");

    auto drawFlat = [&](const VehicleDraw& v, const detail::Mat4& flatten) {
      const MeshGpu& m = meshes[v.kind == VehicleKind::kAircraft ? 0 : 1];
      const auto model = detail::toFloat(detail::multiply(flatten, vehicleModel(v, vehicleScale(v, mpp))));
      gl.UniformMatrix4fv(uModel, 1, GL_FALSE, model.data());
      gl.BindVertexArray(m.vao);
      gl.DrawArrays(GL_TRIANGLES, 0, m.count);
    };
    gl.Uniform1i(uShadow, 1);
    gl.Enable(GL_STENCIL_TEST);
    gl.StencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    // Slot ghosts: each follower's silhouette flattened onto the ground, translucent. The low
    // stencil bits hold a ghost number so that each ghost covers a pixel once.
    const GLint uFlatColour = loc(meshProgram, "uShadowColour");
    const detail::Mat4 down{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
    gl.StencilMask(0x7F);
    for (std::size_t i = 0; i < scene.slots.size(); ++i) {
      const SlotGhost& slot = scene.slots[i];
      VehicleDraw ghost;
      ghost.x = slot.x;
      ghost.y = slot.y;
      ghost.theta = slot.theta;
      ghost.kind = slot.kind;
      ghost.length = slot.length;
      ghost.width = slot.width;
      gl.StencilFunc(GL_NOTEQUAL, static_cast<GLint>(i % 127 + 1), 0x7F);
      gl.Uniform4f(uFlatColour, slot.colour.r, slot.colour.g, slot.colour.b, 0.30f);
      drawFlat(ghost, down);
    }
    if (options.drawShadows) {
      // Planar shadows along the key light; the top stencil bit darkens each pixel once.
      gl.StencilMask(0x80);
      gl.StencilFunc(GL_NOTEQUAL, 0x80, 0x80);
      gl.Uniform4f(uFlatColour, 0.10f, 0.11f, 0.12f, 0.26f);
      const detail::Mat4 flatten{1, 0, 0, 0, 0, 1, 0, 0, -kLightDir[0] / kLightDir[2], -kLightDir[1] / kLightDir[2],
                                 0, 0, 0, 0, 0, 1};
      for (const VehicleDraw& v : scene.vehicles) drawFlat(v, flatten);
    }
    gl.StencilMask(0xFF);  // glClear honours the mask: the next frame must clear every bit
    gl.Disable(GL_STENCIL_TEST);
    gl.Uniform1i(uShadow, 0);

    gl.Enable(GL_DEPTH_TEST);
    gl.DepthFunc(GL_LESS);
    gl.DepthMask(GL_TRUE);
    gl.Disable(GL_BLEND);
    for (const VehicleDraw& v : scene.vehicles) {
      const MeshGpu& m = meshes[v.kind == VehicleKind::kAircraft ? 0 : 1];
      const double scale = vehicleScale(v, mpp);
      const auto model = detail::toFloat(vehicleModel(v, scale));
      // Normal matrix of rotation·diag(sx, sy, sz): rotation·diag(1/sx, 1/sy, 1/sz).
      const double sx = v.length * scale / m.length, sy = v.width * scale / m.width, sz = sx;
      const double c = std::cos(v.theta), s = std::sin(v.theta);
      const float normal[9] = {static_cast<float>(c / sx), static_cast<float>(s / sx), 0.0f,
                               static_cast<float>(-s / sy), static_cast<float>(c / sy), 0.0f,
                               0.0f, 0.0f, static_cast<float>(1.0 / sz)};
      gl.UniformMatrix4fv(uModel, 1, GL_FALSE, model.data());
      gl.UniformMatrix3fv(uNormal, 1, GL_FALSE, normal);
      gl.Uniform3f(uTint, v.colour.r, v.colour.g, v.colour.b);
      if (v.inContact) {
        gl.Uniform3f(uEmissive, 0.30f, 0.0f, 0.0f);
      } else {
        gl.Uniform3f(uEmissive, 0.0f, 0.0f, 0.0f);
      }
      gl.BindVertexArray(m.vao);
      gl.DrawArrays(GL_TRIANGLES, 0, m.count);
    }
    gl.Disable(GL_DEPTH_TEST);
    gl.DepthMask(GL_FALSE);
    gl.Enable(GL_BLEND);
  }

  void buildHud(const SceneSnapshot& scene, const CameraView& view, double mpp) {
    hud->clear();
    const auto L = static_cast<float>(ui * ss);  // one layout pixel in framebuffer pixels
    const Rgba panel{0.09f, 0.10f, 0.12f, 0.74f}, textColour{0.96f, 0.96f, 0.95f, 1.0f};
    const Rgba dim{0.72f, 0.75f, 0.78f, 1.0f};

    // Vehicle labels, beside each vehicle (only for small teams, else they clutter).
    if (static_cast<int>(scene.vehicles.size()) <= options.maxLabels) {
      for (const VehicleDraw& v : scene.vehicles) {
        if (v.label.empty()) continue;
        const Point2 p = view.worldToPixel(v.x, v.y, 0.0, options.width, options.height);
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
    gl.BindBuffer(GL_ARRAY_BUFFER, hudVbo);
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(hud->vertices().size() * sizeof(float)),
                  hud->vertices().data(), GL_STREAM_DRAW);
    gl.DrawArrays(GL_TRIANGLES, 0, hud->vertexCount());
  }

  void render(const SceneSnapshot& scene, const CameraView& view, Image& out) {
    if (!(view.halfHeight > 0.0) || !std::isfinite(view.halfHeight) || !std::isfinite(view.centerX) ||
        !std::isfinite(view.centerY)) {
      throw RenderError("Renderer::render: the camera view needs a finite centre and halfHeight > 0");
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

    drawGround(view, vp);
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
