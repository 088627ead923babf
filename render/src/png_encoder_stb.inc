// Included by png_encoder_stb.cpp and png_encoder_zlib.cpp: one static copy of stb_image_write
// and the function FORMATIONS_PNG_ENCODER around it.
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>

#include <formations/render/error.h>

#include <mutex>
#include <shared_mutex>

namespace formations::render::detail {
namespace {

std::shared_mutex& settingsMutex() {
  static std::shared_mutex m;
  return m;
}

struct StbBuffer {
  unsigned char* data = nullptr;
  ~StbBuffer() { STBIW_FREE(data); }
};

}  // namespace

std::vector<std::uint8_t> FORMATIONS_PNG_ENCODER(const std::uint8_t* pixels, int w, int h, int channels, int level,
                                                 int filter) {
  for (;;) {
    {
      std::shared_lock lock(settingsMutex());
      if (stbi_write_png_compression_level == level && stbi_write_force_png_filter == filter) {
        int length = 0;
        StbBuffer png;
        png.data = stbi_write_png_to_mem(pixels, w * channels, w, h, channels, &length);
        if (png.data == nullptr || length <= 0) throw RenderError("stb_image_write: PNG encoding failed");
        return std::vector<std::uint8_t>(png.data, png.data + length);
      }
    }
    std::unique_lock lock(settingsMutex());
    stbi_write_png_compression_level = level;
    stbi_write_force_png_filter = filter;
  }
}

}  // namespace formations::render::detail
