#include "hud_pass.h"

#include "shaders.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace formations::render::detail {

namespace {

constexpr int kFontBody = 0, kFontTitle = 1, kFontSmall = 2;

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

void HudPass::create(const GlApi& gl, const FrameSettings& s) {
  const float bodyPx = static_cast<float>(15.0 * s.ui * s.ss);
  font_ = std::make_unique<FontAtlas>(s.options.fontPath, std::vector<float>{bodyPx, bodyPx * 1.3f, bodyPx * 0.82f});
  hud_ = std::make_unique<HudBuilder>(*font_);
  program_ = linkProgram(gl, kHudVertex, kHudFragment, "hud");
  gl.GenVertexArrays(1, &vao_);
  gl.GenBuffers(1, &vertices_.buffer);
  gl.BindVertexArray(vao_);
  gl.BindBuffer(GL_ARRAY_BUFFER, vertices_.buffer);
  floatAttributes(gl, {2, 2, 4});  // pixel position, atlas uv, colour
  static_assert(HudBuilder::kFloatsPerVertex == 2 + 2 + 4);
  gl.BindVertexArray(0);

  gl.GenTextures(1, &atlas_);
  gl.BindTexture(GL_TEXTURE_2D, atlas_);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R8, font_->width(), font_->height(), 0, GL_RED, GL_UNSIGNED_BYTE,
                font_->pixels().data());
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

void HudPass::release(const GlApi& gl) {
  gl.DeleteBuffers(1, &vertices_.buffer);
  gl.DeleteVertexArrays(1, &vao_);
  gl.DeleteTextures(1, &atlas_);
  gl.DeleteProgram(program_);
}

void HudPass::build(const FrameSettings& s, const VehicleGeometry& vehicles, const SceneSnapshot& scene,
                    const CameraView& view, double mpp) {
  const RendererOptions& options = s.options;
  const FontAtlas& font = *font_;
  HudBuilder& hud = *hud_;
  hud.clear();
  const auto L = static_cast<float>(s.ui * s.ss);  // one layout pixel in framebuffer pixels
  const Rgba panel{0.09f, 0.10f, 0.12f, 0.80f}, textColour{0.96f, 0.96f, 0.95f, 1.0f};
  const Rgba dim{0.72f, 0.75f, 0.78f, 1.0f};

  // Vehicle labels, beside each vehicle (only for small teams, else they clutter).
  if (static_cast<int>(scene.vehicles.size()) <= options.maxLabels) {
    for (const VehicleDraw& v : scene.vehicles) {
      if (v.label.empty() || !finitePose(v.x, v.y, v.theta)) continue;
      // Label beside the top of the vehicle as drawn (aircraft fly above their ground point).
      const double scale = s.vehicleScale(v, mpp);
      const double top = vehicles.drawnTop(s, v, scale);
      const Point2 p = view.worldToPixel(v.x, v.y, top, options.width, options.height);
      const double r = 0.5 * std::max(v.length, v.width) * s.vehicleScale(v, mpp) / mpp;
      const float x = static_cast<float>((p.x + 0.55 * r) * s.ss) + 4.0f * L;
      const float base = static_cast<float>((p.y - 0.55 * r) * s.ss) - 4.0f * L;
      const float w = font.measure(kFontSmall, v.label);
      const float a = font.ascent(kFontSmall), d = font.descent(kFontSmall);
      hud.roundedRect(x - 3.0f * L, base - a - 1.0f * L, x + w + 3.0f * L, base + d + 1.0f * L, 3.0f * L,
                      {1.0f, 1.0f, 1.0f, 0.78f});
      hud.text(kFontSmall, v.label, std::round(x), std::round(base), {0.12f, 0.13f, 0.15f, 1.0f});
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
      lines.push_back({kFontBody, buffer, scene.contacts > 0 ? Rgba{1.0f, 0.45f, 0.45f, 1.0f} : textColour});
    }
    for (const std::string& extra : scene.hudLines) lines.push_back({kFontBody, extra, dim});
    const float margin = 12.0f * L, pad = 9.0f * L;
    float width = 0.0f, height = 0.0f;
    for (const Line& line : lines) {
      width = std::max(width, font.measure(line.size, line.text));
      height += (font.ascent(line.size) + font.descent(line.size)) * 1.18f;
    }
    hud.roundedRect(margin, margin, margin + width + 2 * pad, margin + height + 2 * pad - 3.0f * L, 7.0f * L, panel);
    float y = margin + pad;
    for (const Line& line : lines) {
      const float a = font.ascent(line.size), d = font.descent(line.size);
      hud.text(line.size, line.text, margin + pad, std::round(y + a), line.colour);
      y += (a + d) * 1.18f;
    }
  }

  if (options.drawScaleBar) {
    const double target = 150.0 * s.ui;  // final pixels
    const double metres = niceNearest(target * mpp);
    const auto bar = static_cast<float>(metres / mpp * s.ss);
    std::string label = formatMetres(metres);
    std::string note = "grid " + formatMetres(s.gridSpacing(view));
    if (view.style == ViewStyle::kOblique) note += ", at centre";
    const float margin = 12.0f * L, pad = 8.0f * L, barH = 6.0f * L;
    const float a = font.ascent(kFontBody), d = font.descent(kFontBody);
    const float noteW = font.measure(kFontSmall, note);
    const float x0 = margin, y1 = static_cast<float>(s.fbHeight) - margin;
    const float width = std::max(bar, font.measure(kFontBody, label) + 8.0f * L + noteW);
    const float top = y1 - 2 * pad - barH - 4.0f * L - (a + d);
    hud.roundedRect(x0, top, x0 + width + 2 * pad, y1, 6.0f * L, {1.0f, 1.0f, 1.0f, 0.80f});
    const float bx = x0 + pad, by = y1 - pad - barH;
    const Rgba dark{0.13f, 0.14f, 0.16f, 1.0f}, light{1.0f, 1.0f, 1.0f, 1.0f};
    hud.rect(bx - 1.0f * L, by - 1.0f * L, bx + bar + 1.0f * L, by + barH + 1.0f * L, dark);
    for (int k = 0; k < 4; ++k) {
      hud.rect(bx + bar * k / 4.0f, by, bx + bar * (k + 1) / 4.0f, by + barH, k % 2 == 0 ? dark : light);
    }
    const float base = std::round(by - 4.0f * L - d);
    const float after = hud.text(kFontBody, label, bx, base, dark);
    hud.text(kFontSmall, note, std::max(after + 8.0f * L, bx + bar - noteW), base, {0.30f, 0.32f, 0.35f, 1.0f});
  }
}

void HudPass::draw(const GlApi& gl, const FrameSettings& s) {
  if (hud_->vertexCount() == 0) return;
  gl.UseProgram(program_);
  gl.Uniform2f(uniform(gl, program_, "uScreen"), static_cast<float>(s.fbWidth), static_cast<float>(s.fbHeight));
  gl.Uniform1i(uniform(gl, program_, "uAtlas"), 0);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, atlas_);
  gl.BindVertexArray(vao_);
  refill(gl, GL_ARRAY_BUFFER, vertices_, hud_->vertices().data(), hud_->vertices().size() * sizeof(float));
  gl.DrawArrays(GL_TRIANGLES, 0, hud_->vertexCount());
}

}  // namespace formations::render::detail
