#include <formations/render/error.h>
#include <formations/render/font.h>

#include "font_atlas.h"

#define STB_TRUETYPE_IMPLEMENTATION
#define STBTT_STATIC
#include <stb/stb_truetype.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace formations::render {

std::string findDefaultFont() {
  std::vector<std::string> candidates;
  if (const char* env = std::getenv("FORMATIONS_FONT"); env != nullptr && *env != '\0') candidates.push_back(env);
  for (const char* path : {"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",  // Debian, Ubuntu
                           "/usr/share/fonts/dejavu/DejaVuSans.ttf",           // Fedora
                           "/usr/share/fonts/TTF/DejaVuSans.ttf",              // Arch
                           "/usr/local/share/fonts/DejaVuSans.ttf"}) {
    candidates.emplace_back(path);
  }
  std::string tried;
  for (const std::string& path : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(path, ec)) return path;
    tried += (tried.empty() ? "" : ", ") + path;
  }
  throw RenderError("HUD font DejaVuSans.ttf not found (install fonts-dejavu-core or set FORMATIONS_FONT); tried " +
                    tried);
}

namespace detail {
namespace {

// Symbols beyond ASCII that HUD lines may use.
constexpr int kExtraCodepoints[] = {0x00B0, 0x00B1, 0x00B2, 0x00B5, 0x00B7, 0x00D7, 0x0394, 0x03B8,
                                    0x03C0, 0x03C9, 0x2013, 0x2014, 0x2026, 0x2192, 0x2248, 0x2264,
                                    0x2265, 0x2212};
constexpr int kExtraCount = static_cast<int>(sizeof kExtraCodepoints / sizeof kExtraCodepoints[0]);
constexpr int kFirstAscii = 32, kAsciiCount = 95;

// Decodes one UTF-8 code point at text[i], advancing i; malformed bytes give U+FFFD.
int nextCodepoint(std::string_view text, std::size_t& i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned c = byte(i++);
  if (c < 0x80) return static_cast<int>(c);
  int extra = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : -1;
  if (extra < 0) return 0xFFFD;
  int cp = static_cast<int>(c & (0x3Fu >> extra));
  for (; extra > 0; --extra) {
    if (i >= text.size() || (byte(i) & 0xC0u) != 0x80u) return 0xFFFD;
    cp = (cp << 6) | static_cast<int>(byte(i++) & 0x3Fu);
  }
  return cp;
}

}  // namespace

struct FontAtlas::State {
  std::vector<unsigned char> file;
  stbtt_fontinfo info{};
  std::vector<float> sizes, scales;
  std::vector<std::vector<stbtt_packedchar>> ascii, extra;  // per size
};

FontAtlas::FontAtlas(const std::string& path, const std::vector<float>& pixelSizes)
    : state_(std::make_unique<State>()) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw RenderError("HUD font file not found or unreadable: " + path);
  state_->file.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  const int offset = stbtt_GetFontOffsetForIndex(state_->file.data(), 0);
  if (state_->file.size() < 12 || offset < 0 || !stbtt_InitFont(&state_->info, state_->file.data(), offset)) {
    throw RenderError("HUD font file is not a TrueType font: " + path);
  }
  state_->sizes = pixelSizes;
  // Grow the atlas until every size fits; 4 extra rows at the bottom hold the white texels.
  for (int side = 256;; side *= 2) {
    if (side > 4096) throw RenderError("HUD font sizes too large to bake: " + path);
    const int packHeight = side;
    width_ = side;
    height_ = packHeight + 4;
    pixels_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 0);
    stbtt_pack_context pack{};
    if (!stbtt_PackBegin(&pack, pixels_.data(), width_, packHeight, width_, 1, nullptr)) {
      throw RenderError("stb_truetype: cannot start packing the font atlas");
    }
    stbtt_PackSetOversampling(&pack, 2, 2);
    state_->ascii.assign(pixelSizes.size(), std::vector<stbtt_packedchar>(kAsciiCount));
    state_->extra.assign(pixelSizes.size(), std::vector<stbtt_packedchar>(kExtraCount));
    std::vector<stbtt_pack_range> ranges;
    for (std::size_t s = 0; s < pixelSizes.size(); ++s) {
      stbtt_pack_range a{};
      a.font_size = pixelSizes[s];
      a.first_unicode_codepoint_in_range = kFirstAscii;
      a.num_chars = kAsciiCount;
      a.chardata_for_range = state_->ascii[s].data();
      ranges.push_back(a);
      stbtt_pack_range e{};
      e.font_size = pixelSizes[s];
      e.array_of_unicode_codepoints = const_cast<int*>(kExtraCodepoints);
      e.num_chars = kExtraCount;
      e.chardata_for_range = state_->extra[s].data();
      ranges.push_back(e);
    }
    const int ok = stbtt_PackFontRanges(&pack, state_->file.data(), 0, ranges.data(), static_cast<int>(ranges.size()));
    stbtt_PackEnd(&pack);
    if (ok) break;
  }
  for (int y = height_ - 4; y < height_; ++y)
    for (int x = 0; x < 4; ++x) pixels_[static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + static_cast<std::size_t>(x)] = 255;
  whiteS_ = 2.0f / static_cast<float>(width_);
  whiteT_ = (static_cast<float>(height_) - 2.0f) / static_cast<float>(height_);
  for (float size : pixelSizes) state_->scales.push_back(stbtt_ScaleForPixelHeight(&state_->info, size));
}

FontAtlas::~FontAtlas() = default;

float FontAtlas::ascent(int size) const {
  int a = 0, d = 0, gap = 0;
  stbtt_GetFontVMetrics(&state_->info, &a, &d, &gap);
  return static_cast<float>(a) * state_->scales[static_cast<std::size_t>(size)];
}

float FontAtlas::descent(int size) const {
  int a = 0, d = 0, gap = 0;
  stbtt_GetFontVMetrics(&state_->info, &a, &d, &gap);
  return -static_cast<float>(d) * state_->scales[static_cast<std::size_t>(size)];
}

float FontAtlas::layout(int size, std::string_view text, float x, float y, std::vector<Quad>* out) const {
  const auto s = static_cast<std::size_t>(size);
  const float scale = state_->scales[s];
  int previous = 0;
  for (std::size_t i = 0; i < text.size();) {
    int cp = nextCodepoint(text, i);
    const stbtt_packedchar* chars = nullptr;
    int index = -1;
    if (cp >= kFirstAscii && cp < kFirstAscii + kAsciiCount) {
      chars = state_->ascii[s].data();
      index = cp - kFirstAscii;
    } else {
      for (int k = 0; k < kExtraCount; ++k)
        if (kExtraCodepoints[k] == cp) {
          chars = state_->extra[s].data();
          index = k;
        }
      if (index < 0) {  // not baked: draw '?'
        cp = '?';
        chars = state_->ascii[s].data();
        index = '?' - kFirstAscii;
      }
    }
    if (previous != 0) x += scale * static_cast<float>(stbtt_GetCodepointKernAdvance(&state_->info, previous, cp));
    previous = cp;
    stbtt_aligned_quad q{};
    stbtt_GetPackedQuad(chars, width_, height_, index, &x, &y, &q, 0);
    if (out != nullptr && q.x1 > q.x0) out->push_back({q.x0, q.y0, q.x1, q.y1, q.s0, q.t0, q.s1, q.t1});
  }
  return x;
}

}  // namespace detail
}  // namespace formations::render
