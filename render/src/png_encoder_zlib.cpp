// stb_image_write with zlib's deflate and CRC (about 3× faster than stb's own at level 1, and
// smaller files).
#include "png_encoders.h"

#include <zlib.h>

#include <cstdlib>

namespace {

// STBIW_ZLIB_COMPRESS contract: returns a malloc'ed zlib stream (STBIW_FREE releases it).
unsigned char* zlibCompress(unsigned char* data, int length, int* outLength, int level) {
  uLongf bound = compressBound(static_cast<uLong>(length));
  auto* out = static_cast<unsigned char*>(std::malloc(bound));
  if (out == nullptr) return nullptr;
  if (compress2(out, &bound, data, static_cast<uLong>(length), level < 0 ? 0 : level > 9 ? 9 : level) != Z_OK) {
    std::free(out);
    return nullptr;
  }
  *outLength = static_cast<int>(bound);
  return out;
}

}  // namespace

#define STBIW_ZLIB_COMPRESS zlibCompress
#define STBIW_CRC32(buffer, length) static_cast<unsigned int>(crc32(0, buffer, static_cast<uInt>(length)))
#define FORMATIONS_PNG_ENCODER encodePngZlib
#include "png_encoder_stb.inc"
