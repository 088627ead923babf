#pragma once
// Vehicle meshes from Wavefront OBJ files (tinyobjloader): flat-shaded indexed triangles, plus
// position-only index lists for the flattened passes (shadows, slot ghosts).
#include <cstdint>
#include <string>
#include <vector>

namespace formations::render::detail {

/// A vehicle mesh ready for upload.
struct MeshData {
  static constexpr int kFloatsPerVertex = 10;
  std::vector<float> vertices;          ///< position (3), flat normal (3), colour (3), tint weight (1)
  std::vector<std::uint32_t> indices;   ///< triangles into `vertices`
  std::vector<float> positions;         ///< unique positions (3 floats each)
  std::vector<std::uint32_t> solid;     ///< every non-detail triangle, into `positions`
  std::vector<std::uint32_t> footprint; ///< upward-facing non-detail triangles only: they cover the top view
  /// The connected parts of `solid` (triangles sharing OBJ vertices), each as its indices into
  /// `positions`. Each part is meant to be convex: the flattened passes draw the convex hull of
  /// each part's projection, which is its exact shadow or top view when it is. Largest first.
  std::vector<std::vector<std::uint32_t>> parts;
  float length = 1.0f;  ///< extent along +x after centring, mesh units
  float width = 1.0f;   ///< extent along +y after centring, mesh units
  float height = 1.0f;  ///< extent along +z (the mesh is shifted so that it starts at z = 0)
};

/// Loads `path`: centres the footprint on the origin, puts the lowest point at z = 0 and
/// computes flat normals. Materials named "tint…" take the vehicle colour times Kd, the others
/// keep Kd; faces without a material are tinted; faces of "detail…" materials are left out of
/// the flattened passes. Faces must wind counter-clockwise seen from outside. Throws RenderError
/// naming the file.
MeshData loadMesh(const std::string& path);

}  // namespace formations::render::detail
