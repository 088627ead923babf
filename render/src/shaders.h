#pragma once
// GLSL 3.30 core sources of the renderer's programs.

namespace formations::render::detail {

// Vehicles, already placed in the world on the CPU: position (m), normal (world frame), colour
// with opacity, emissive red. uPass 0 lights the mesh, 1 keeps the vertex colour (slot ghosts and
// planar shadows, flattened onto the ground already). The meshes are flat-shaded, so lighting
// per vertex and a flat output (each face takes its provoking vertex) look the same as per
// fragment, and leave llvmpipe one constant to set up per triangle and nothing to compute per
// fragment.
inline constexpr const char* kMeshVertex = R"(#version 330 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec4 aColour;
layout(location = 3) in float aEmissive;
uniform mat4 uViewProj;
uniform int uPass;
uniform vec3 uLightDir;
uniform vec3 uEye;
flat out vec4 vColour;
void main() {
  gl_Position = uViewProj * vec4(aPos, 1.0);
  if (uPass != 0) {
    vColour = aColour;
    return;
  }
  vec3 n = normalize(aNormal);
  // Key light plus a sky/ground hemisphere ambient and a weak specular highlight.
  float diffuse = max(dot(n, uLightDir), 0.0);
  vec3 ambient = mix(vec3(0.26, 0.25, 0.24), vec3(0.47, 0.49, 0.53), 0.5 + 0.5 * n.z);
  vec3 h = normalize(uLightDir + normalize(uEye - aPos));
  float specular = 0.18 * pow(max(dot(n, h), 0.0), 40.0);
  vec3 c = aColour.rgb * (ambient + 0.60 * diffuse) + vec3(specular) + vec3(aEmissive, 0.0, 0.0);
  vColour = vec4(min(c, vec3(1.0)), 1.0);
}
)";

inline constexpr const char* kMeshFragment = R"(#version 330 core
flat in vec4 vColour;
out vec4 fragColour;
void main() { fragColour = vColour; }
)";

// Ground: anti-aliased metric grid from screen-space derivatives, fading to the sky far away.
inline constexpr const char* kGroundVertex = R"(#version 330 core
layout(location = 0) in vec2 aCorner;
uniform mat4 uViewProj;
uniform vec2 uOrigin;
uniform float uHalfSize;
out vec2 vLocal;
void main() {
  vLocal = aCorner * uHalfSize;
  gl_Position = uViewProj * vec4(vLocal + uOrigin, 0.0, 1.0);
}
)";

inline constexpr const char* kGroundFragment = R"(#version 330 core
in vec2 vLocal;
uniform float uSpacing;
uniform vec3 uGround;
uniform vec3 uMinor;
uniform vec3 uMajor;
uniform vec3 uSky;
uniform float uMinorWidth;
uniform float uMajorWidth;
uniform vec2 uFogCentre;
uniform vec2 uFog;
out vec4 fragColour;
float lines(vec2 coord, float widthPx) {
  vec2 cellsPerPixel = max(fwidth(coord), vec2(1e-6));
  vec2 distPx = abs(fract(coord + 0.5) - 0.5) / cellsPerPixel;
  vec2 coverage = clamp(0.5 * widthPx + 0.5 - distPx, 0.0, 1.0);
  // Fade lines out where cells shrink towards a pixel (no moire at the horizon).
  coverage *= clamp(1.0 - (cellsPerPixel - 0.12) / 0.2, 0.0, 1.0);
  return max(coverage.x, coverage.y);
}
void main() {
  vec3 c = uGround;
  c = mix(c, uMinor, lines(vLocal / uSpacing, uMinorWidth));
  c = mix(c, uMajor, lines(vLocal / (5.0 * uSpacing), uMajorWidth));
  if (uFog.y > 0.0) c = mix(c, uSky, smoothstep(uFog.x, uFog.y, length(vLocal - uFogCentre)));
  fragColour = vec4(c, 1.0);
}
)";

// Ground overlays (trails, paths, ghosts, rings): coloured translucent triangles.
inline constexpr const char* kOverlayVertex = R"(#version 330 core
layout(location = 0) in vec3 aPos;
layout(location = 1) in vec4 aColour;
layout(location = 2) in vec2 aFade;
uniform mat4 uViewProj;
out vec4 vColour;
out vec2 vFade;
void main() {
  vColour = aColour;
  vFade = aFade;
  gl_Position = uViewProj * vec4(aPos, 1.0);
}
)";

// Opacity times the band's edge fade: clamp(k - |t|, 0, 1) (see OverlayBuilder).
inline constexpr const char* kOverlayFragment = R"(#version 330 core
in vec4 vColour;
in vec2 vFade;
out vec4 fragColour;
void main() { fragColour = vec4(vColour.rgb, vColour.a * clamp(vFade.y - abs(vFade.x), 0.0, 1.0)); }
)";

// HUD: pixel-space quads, alpha from the font atlas (solid shapes sample its white texels).
inline constexpr const char* kHudVertex = R"(#version 330 core
layout(location = 0) in vec2 aPos;
layout(location = 1) in vec2 aUv;
layout(location = 2) in vec4 aColour;
uniform vec2 uScreen;
out vec2 vUv;
out vec4 vColour;
void main() {
  vUv = aUv;
  vColour = aColour;
  gl_Position = vec4(aPos.x / uScreen.x * 2.0 - 1.0, 1.0 - aPos.y / uScreen.y * 2.0, 0.0, 1.0);
}
)";

inline constexpr const char* kHudFragment = R"(#version 330 core
in vec2 vUv;
in vec4 vColour;
uniform sampler2D uAtlas;
out vec4 fragColour;
void main() { fragColour = vec4(vColour.rgb, vColour.a * texture(uAtlas, vUv).r); }
)";

// Composite of the supersampled vehicle layer: bilinear sampling at the centre of each 2×2 block
// of the double-size layer is exactly their average (a box filter); the layer is premultiplied.
inline constexpr const char* kCompositeVertex = R"(#version 330 core
layout(location = 0) in vec2 aPos;
uniform vec2 uSize;
void main() { gl_Position = vec4(aPos / uSize * 2.0 - 1.0, 0.0, 1.0); }
)";

inline constexpr const char* kCompositeFragment = R"(#version 330 core
uniform sampler2D uLayer;
uniform vec2 uSize;
out vec4 fragColour;
void main() { fragColour = texture(uLayer, gl_FragCoord.xy / uSize); }
)";

// Clear of the mesh layer's boxes (positions in final pixels like the composite): transparent
// colour at the far plane; the stencil is replaced by the draw state.
inline constexpr const char* kLayerClearVertex = R"(#version 330 core
layout(location = 0) in vec2 aPos;
uniform vec2 uSize;
void main() { gl_Position = vec4(aPos / uSize * 2.0 - 1.0, 1.0, 1.0); }
)";

inline constexpr const char* kLayerClearFragment = R"(#version 330 core
out vec4 fragColour;
void main() { fragColour = vec4(0.0); }
)";

}  // namespace formations::render::detail
