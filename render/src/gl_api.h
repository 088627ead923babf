#pragma once
// The GL entry points the renderer uses, loaded through GlContext::getProcAddress so that the
// library links neither libGL nor libOSMesa (both backends are loaded at run time).
#include <formations/render/gl_context.h>

#include <GL/glcorearb.h>

namespace formations::render::detail {

#define FORMATIONS_GL_FUNCTIONS(X)                                         \
  X(PFNGLGETSTRINGPROC, GetString)                                         \
  X(PFNGLGETSTRINGIPROC, GetStringi)                                       \
  X(PFNGLGETINTEGERVPROC, GetIntegerv)                                     \
  X(PFNGLGETERRORPROC, GetError)                                           \
  X(PFNGLVIEWPORTPROC, Viewport)                                           \
  X(PFNGLSCISSORPROC, Scissor)                                             \
  X(PFNGLCLEARCOLORPROC, ClearColor)                                       \
  X(PFNGLCLEARPROC, Clear)                                                 \
  X(PFNGLCLEARSTENCILPROC, ClearStencil)                                   \
  X(PFNGLENABLEPROC, Enable)                                               \
  X(PFNGLDISABLEPROC, Disable)                                             \
  X(PFNGLBLENDFUNCSEPARATEPROC, BlendFuncSeparate)                         \
  X(PFNGLDEPTHFUNCPROC, DepthFunc)                                         \
  X(PFNGLDEPTHMASKPROC, DepthMask)                                         \
  X(PFNGLCOLORMASKPROC, ColorMask)                                         \
  X(PFNGLSTENCILFUNCPROC, StencilFunc)                                     \
  X(PFNGLSTENCILOPPROC, StencilOp)                                         \
  X(PFNGLSTENCILMASKPROC, StencilMask)                                     \
  X(PFNGLCULLFACEPROC, CullFace)                                           \
  X(PFNGLPIXELSTOREIPROC, PixelStorei)                                     \
  X(PFNGLREADPIXELSPROC, ReadPixels)                                       \
  X(PFNGLREADBUFFERPROC, ReadBuffer)                                       \
  X(PFNGLDRAWBUFFERPROC, DrawBuffer)                                       \
  X(PFNGLFINISHPROC, Finish)                                               \
  X(PFNGLGENBUFFERSPROC, GenBuffers)                                       \
  X(PFNGLDELETEBUFFERSPROC, DeleteBuffers)                                 \
  X(PFNGLBINDBUFFERPROC, BindBuffer)                                       \
  X(PFNGLBUFFERDATAPROC, BufferData)                                       \
  X(PFNGLGENVERTEXARRAYSPROC, GenVertexArrays)                             \
  X(PFNGLDELETEVERTEXARRAYSPROC, DeleteVertexArrays)                       \
  X(PFNGLBINDVERTEXARRAYPROC, BindVertexArray)                             \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, EnableVertexAttribArray)             \
  X(PFNGLVERTEXATTRIBPOINTERPROC, VertexAttribPointer)                     \
  X(PFNGLCREATESHADERPROC, CreateShader)                                   \
  X(PFNGLSHADERSOURCEPROC, ShaderSource)                                   \
  X(PFNGLCOMPILESHADERPROC, CompileShader)                                 \
  X(PFNGLGETSHADERIVPROC, GetShaderiv)                                     \
  X(PFNGLGETSHADERINFOLOGPROC, GetShaderInfoLog)                           \
  X(PFNGLDELETESHADERPROC, DeleteShader)                                   \
  X(PFNGLCREATEPROGRAMPROC, CreateProgram)                                 \
  X(PFNGLATTACHSHADERPROC, AttachShader)                                   \
  X(PFNGLBINDATTRIBLOCATIONPROC, BindAttribLocation)                       \
  X(PFNGLLINKPROGRAMPROC, LinkProgram)                                     \
  X(PFNGLGETPROGRAMIVPROC, GetProgramiv)                                   \
  X(PFNGLGETPROGRAMINFOLOGPROC, GetProgramInfoLog)                         \
  X(PFNGLDELETEPROGRAMPROC, DeleteProgram)                                 \
  X(PFNGLUSEPROGRAMPROC, UseProgram)                                       \
  X(PFNGLGETUNIFORMLOCATIONPROC, GetUniformLocation)                       \
  X(PFNGLUNIFORM1IPROC, Uniform1i)                                         \
  X(PFNGLUNIFORM1FPROC, Uniform1f)                                         \
  X(PFNGLUNIFORM2FPROC, Uniform2f)                                         \
  X(PFNGLUNIFORM3FPROC, Uniform3f)                                         \
  X(PFNGLUNIFORM4FPROC, Uniform4f)                                         \
  X(PFNGLUNIFORMMATRIX3FVPROC, UniformMatrix3fv)                           \
  X(PFNGLUNIFORMMATRIX4FVPROC, UniformMatrix4fv)                           \
  X(PFNGLGENTEXTURESPROC, GenTextures)                                     \
  X(PFNGLDELETETEXTURESPROC, DeleteTextures)                               \
  X(PFNGLBINDTEXTUREPROC, BindTexture)                                     \
  X(PFNGLACTIVETEXTUREPROC, ActiveTexture)                                 \
  X(PFNGLTEXIMAGE2DPROC, TexImage2D)                                       \
  X(PFNGLTEXSUBIMAGE2DPROC, TexSubImage2D)                                 \
  X(PFNGLTEXPARAMETERIPROC, TexParameteri)                                 \
  X(PFNGLGENFRAMEBUFFERSPROC, GenFramebuffers)                             \
  X(PFNGLDELETEFRAMEBUFFERSPROC, DeleteFramebuffers)                       \
  X(PFNGLBINDFRAMEBUFFERPROC, BindFramebuffer)                             \
  X(PFNGLFRAMEBUFFERRENDERBUFFERPROC, FramebufferRenderbuffer)             \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, FramebufferTexture2D)                   \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, CheckFramebufferStatus)               \
  X(PFNGLGENRENDERBUFFERSPROC, GenRenderbuffers)                           \
  X(PFNGLDELETERENDERBUFFERSPROC, DeleteRenderbuffers)                     \
  X(PFNGLBINDRENDERBUFFERPROC, BindRenderbuffer)                           \
  X(PFNGLRENDERBUFFERSTORAGEPROC, RenderbufferStorage)                     \
  X(PFNGLRENDERBUFFERSTORAGEMULTISAMPLEPROC, RenderbufferStorageMultisample) \
  X(PFNGLBLITFRAMEBUFFERPROC, BlitFramebuffer)                             \
  X(PFNGLBUFFERSUBDATAPROC, BufferSubData)                                 \
  X(PFNGLVERTEXATTRIBDIVISORPROC, VertexAttribDivisor)                     \
  X(PFNGLDRAWELEMENTSPROC, DrawElements)                                   \
  X(PFNGLDRAWELEMENTSINSTANCEDPROC, DrawElementsInstanced)                 \
  X(PFNGLDRAWARRAYSPROC, DrawArrays)

/// The loaded GL entry points, called as gl.Clear(…).
struct GlApi {
#define FORMATIONS_GL_MEMBER(type, name) type name = nullptr;
  FORMATIONS_GL_FUNCTIONS(FORMATIONS_GL_MEMBER)
#undef FORMATIONS_GL_MEMBER

  /// Loads every entry point from `context` (current); throws RenderError naming the missing ones.
  void load(const GlContext& context);
};

}  // namespace formations::render::detail
