#pragma once
// Vehicle meshes from Wavefront OBJ files (tinyobjloader), flattened to flat-shaded triangles.
#include <string>
#include <vector>

namespace formations::render::detail {

/// Interleaved triangle vertices: position (3), normal (3), colour (3), tint weight (1).
struct MeshData {
  static constexpr int kFloatsPerVertex = 10;
  std::vector<float> vertices;
  int vertexCount = 0;
  float length = 1.0f;  ///< extent along +x after centring, mesh units
  float width = 1.0f;   ///< extent along +y after centring, mesh units
  float height = 1.0f;  ///< extent along +z (the mesh is shifted so that it starts at z = 0)
};

/// Loads `path`: centres the footprint on the origin, puts the lowest point at z = 0 and
/// computes flat normals. Materials named "tint…" take the vehicle colour times Kd, the others
/// keep Kd; faces without a material are tinted. Throws RenderError naming the file.
MeshData loadMesh(const std::string& path);

}  // namespace formations::render::detail
