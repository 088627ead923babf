#pragma once
// Small GL helpers shared by the passes: shader programs, vertex streams refilled every frame,
// interleaved float attributes and the vertex array of an indexed pair of streams.
#include "gl_api.h"

#include <cstddef>
#include <initializer_list>

namespace formations::render::detail {

/// Compiles and links a program from GLSL sources; throws RenderError with the compiler's log,
/// naming the program `name`.
GLuint linkProgram(const GlApi& gl, const char* vertex, const char* fragment, const char* name);

/// The location of uniform `name` in `program` (-1 when the program has none).
inline GLint uniform(const GlApi& gl, GLuint program, const char* name) {
  return gl.GetUniformLocation(program, name);
}

/// A GL buffer refilled every frame; it only grows, so steady state allocates nothing.
struct Stream {
  GLuint buffer = 0;
  std::size_t capacity = 0;
};

/// Refills `stream` (bound to `target`) with `bytes` of `data`, growing it only when needed.
void refill(const GlApi& gl, GLenum target, Stream& stream, const void* data, std::size_t bytes);

/// Attributes 0, 1, … of the bound vertex array: float vectors of these sizes, interleaved in
/// that order in the bound GL_ARRAY_BUFFER, nothing else in a vertex.
void floatAttributes(const GlApi& gl, std::initializer_list<int> sizes);

/// A vertex array drawn with indices: interleaved float vertices and 32-bit indices, both
/// refilled every frame.
struct IndexedStreams {
  GLuint vao = 0;
  Stream vertices, indices;

  /// Makes the vertex array and both streams, with float attributes of `sizes` as in
  /// floatAttributes (context current).
  void create(const GlApi& gl, std::initializer_list<int> sizes);
  /// Deletes them (context current).
  void release(const GlApi& gl);
};

}  // namespace formations::render::detail
