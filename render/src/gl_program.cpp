#include "gl_program.h"

#include <formations/render/error.h>

#include <algorithm>
#include <optional>
#include <string>

namespace formations::render::detail {

namespace {

// The info log of a shader or program whose `status` query (GL_COMPILE_STATUS, GL_LINK_STATUS)
// says it failed; nothing when it succeeded. `getiv` and `getLog` are the object's pair of GL
// queries (glGetShaderiv and glGetShaderInfoLog, or the program ones).
template <class Getiv, class GetLog>
std::optional<std::string> failureLog(GLuint object, GLenum status, Getiv getiv, GetLog getLog) {
  GLint ok = 0;
  getiv(object, status, &ok);
  if (ok) return std::nullopt;
  char log[2048] = {};
  getLog(object, sizeof log, nullptr, log);
  return std::string(log);
}

GLuint compile(const GlApi& gl, GLenum type, const char* source, const char* name) {
  const GLuint shader = gl.CreateShader(type);
  gl.ShaderSource(shader, 1, &source, nullptr);
  gl.CompileShader(shader);
  if (const std::optional<std::string> log = failureLog(shader, GL_COMPILE_STATUS, gl.GetShaderiv, gl.GetShaderInfoLog)) {
    gl.DeleteShader(shader);
    throw RenderError(std::string("GLSL compile error in the ") + name + " shader: " + *log);
  }
  return shader;
}

}  // namespace

GLuint linkProgram(const GlApi& gl, const char* vertex, const char* fragment, const char* name) {
  const GLuint vs = compile(gl, GL_VERTEX_SHADER, vertex, name), fs = compile(gl, GL_FRAGMENT_SHADER, fragment, name);
  const GLuint program = gl.CreateProgram();
  gl.AttachShader(program, vs);
  gl.AttachShader(program, fs);
  gl.LinkProgram(program);
  gl.DeleteShader(vs);
  gl.DeleteShader(fs);
  if (const std::optional<std::string> log = failureLog(program, GL_LINK_STATUS, gl.GetProgramiv, gl.GetProgramInfoLog))
    throw RenderError(std::string("GLSL link error in the ") + name + " program: " + *log);
  return program;
}

void refill(const GlApi& gl, GLenum target, Stream& stream, const void* data, std::size_t bytes) {
  gl.BindBuffer(target, stream.buffer);
  if (bytes > stream.capacity) {
    stream.capacity = std::max<std::size_t>(bytes + bytes / 2, 4096);
    gl.BufferData(target, static_cast<GLsizeiptr>(stream.capacity), nullptr, GL_DYNAMIC_DRAW);
  }
  if (bytes > 0) gl.BufferSubData(target, 0, static_cast<GLsizeiptr>(bytes), data);
}

void floatAttributes(const GlApi& gl, std::initializer_list<int> sizes) {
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

void IndexedStreams::create(const GlApi& gl, std::initializer_list<int> sizes) {
  gl.GenVertexArrays(1, &vao);
  gl.GenBuffers(1, &vertices.buffer);
  gl.GenBuffers(1, &indices.buffer);
  gl.BindVertexArray(vao);
  gl.BindBuffer(GL_ELEMENT_ARRAY_BUFFER, indices.buffer);
  gl.BindBuffer(GL_ARRAY_BUFFER, vertices.buffer);
  floatAttributes(gl, sizes);
  gl.BindVertexArray(0);
}

void IndexedStreams::release(const GlApi& gl) {
  gl.DeleteBuffers(1, &vertices.buffer);
  gl.DeleteBuffers(1, &indices.buffer);
  gl.DeleteVertexArrays(1, &vao);
}

}  // namespace formations::render::detail
