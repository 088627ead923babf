// stb_image_write with its built-in deflate.
#include "png_encoders.h"

#define FORMATIONS_PNG_ENCODER encodePngStb
#include "png_encoder_stb.inc"
