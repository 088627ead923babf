#include "mesh.h"

#include <formations/render/error.h>

#define TINYOBJLOADER_IMPLEMENTATION
#include <tiny_obj_loader.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>

namespace formations::render::detail {

MeshData loadMesh(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw RenderError("vehicle mesh file not found: " + path +
                      " (RendererOptions::meshDir or FORMATIONS_ASSETS_DIR must hold aircraft.obj and car.obj)");
  }
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(path, config)) {
    throw RenderError("cannot parse vehicle mesh " + path + ": " + reader.Error());
  }
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  const auto& materials = reader.GetMaterials();

  struct Corner {
    std::array<float, 3> p;
    std::array<float, 3> colour;
    float tint;
    bool detail;  // left out of the flattened passes
    std::uint32_t vertex;  // the OBJ vertex index (parts are connected through these)
  };
  std::vector<Corner> corners;
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    const auto& mesh = shape.mesh;
    std::size_t offset = 0;
    for (std::size_t f = 0; f < mesh.num_face_vertices.size(); ++f) {
      const std::size_t n = mesh.num_face_vertices[f];
      std::array<float, 3> colour{1.0f, 1.0f, 1.0f};
      float tint = 1.0f;
      bool detail = false;
      const int m = f < mesh.material_ids.size() ? mesh.material_ids[f] : -1;
      if (m >= 0 && static_cast<std::size_t>(m) < materials.size()) {
        const auto& mat = materials[static_cast<std::size_t>(m)];
        colour = {mat.diffuse[0], mat.diffuse[1], mat.diffuse[2]};
        tint = mat.name.rfind("tint", 0) == 0 ? 1.0f : 0.0f;
        detail = mat.name.rfind("detail", 0) == 0;
      }
      for (std::size_t k = 0; k < n; ++k) {
        const int vi = mesh.indices[offset + k].vertex_index;
        if (vi < 0 || static_cast<std::size_t>(3 * vi + 2) >= attrib.vertices.size()) {
          throw RenderError("vehicle mesh " + path + ": face " + std::to_string(f) + " indexes a missing vertex");
        }
        const auto v = static_cast<std::size_t>(vi);
        corners.push_back(
            {{attrib.vertices[3 * v], attrib.vertices[3 * v + 1], attrib.vertices[3 * v + 2]}, colour, tint, detail,
             static_cast<std::uint32_t>(v)});
      }
      offset += n;
    }
  }
  if (corners.empty() || corners.size() % 3 != 0) {
    throw RenderError("vehicle mesh " + path + " has no triangles");
  }
  std::array<float, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<float>::infinity());
  hi.fill(-std::numeric_limits<float>::infinity());
  for (const Corner& c : corners)
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], c.p[i]);
      hi[i] = std::max(hi[i], c.p[i]);
    }
  const std::array<float, 3> shift{-0.5f * (lo[0] + hi[0]), -0.5f * (lo[1] + hi[1]), -lo[2]};

  MeshData data;
  data.length = hi[0] - lo[0];
  data.width = hi[1] - lo[1];
  data.height = hi[2] - lo[2];
  if (!(data.length > 0.0f) || !(data.width > 0.0f)) throw RenderError("vehicle mesh " + path + " is flat");
  // Shared corners of a flat face (same position, normal and colour) become one indexed vertex.
  std::map<std::array<float, 10>, std::uint32_t> shaded;
  std::map<std::array<float, 3>, std::uint32_t> unique;
  // Parts: union-find over the OBJ vertices of the solid triangles. (Not over positions: parts
  // that merely touch, a panel on the body, stay apart and each stays convex.)
  std::vector<std::uint32_t> parent(attrib.vertices.size() / 3), positionOf(parent.size(), 0);
  std::vector<char> used(parent.size(), 0);
  for (std::uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
  auto root = [&](std::uint32_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (std::size_t t = 0; t < corners.size(); t += 3) {
    std::array<std::array<float, 3>, 3> p{};
    for (std::size_t k = 0; k < 3; ++k)
      for (int i = 0; i < 3; ++i) p[k][i] = corners[t + k].p[i] + shift[i];
    const std::array<float, 3> u{p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]};
    const std::array<float, 3> w{p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]};
    std::array<float, 3> n{u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const float len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0.0f)) continue;  // degenerate triangle
    n = {n[0] / len, n[1] / len, n[2] / len};
    std::array<std::uint32_t, 3> flat{};
    for (std::size_t k = 0; k < 3; ++k) {
      const Corner& corner = corners[t + k];
      const std::array<float, 10> key{p[k][0], p[k][1], p[k][2], n[0], n[1], n[2],
                                      corner.colour[0], corner.colour[1], corner.colour[2], corner.tint};
      auto [it, added] = shaded.emplace(key, static_cast<std::uint32_t>(shaded.size()));
      if (added) data.vertices.insert(data.vertices.end(), key.begin(), key.end());
      data.indices.push_back(it->second);
      auto [jt, fresh] = unique.emplace(p[k], static_cast<std::uint32_t>(unique.size()));
      if (fresh) data.positions.insert(data.positions.end(), p[k].begin(), p[k].end());
      flat[k] = jt->second;
    }
    if (corners[t].detail) continue;  // wheels and lights: too small to matter in a shadow
    data.solid.insert(data.solid.end(), flat.begin(), flat.end());
    for (std::size_t k = 0; k < 3; ++k) {
      used[corners[t + k].vertex] = 1;
      positionOf[corners[t + k].vertex] = flat[k];
      parent[root(corners[t + k].vertex)] = root(corners[t].vertex);
    }
    // Faces are outward, so for a closed mesh the upward ones tile its top-view silhouette.
    if (n[2] > 1e-3f) data.footprint.insert(data.footprint.end(), flat.begin(), flat.end());
  }
  if (data.indices.empty()) throw RenderError("vehicle mesh " + path + " has only degenerate triangles");
  std::map<std::uint32_t, std::size_t> partOf;
  for (std::uint32_t i = 0; i < parent.size(); ++i) {
    if (!used[i]) continue;
    auto [it, added] = partOf.emplace(root(i), data.parts.size());
    if (added) data.parts.emplace_back();
    std::vector<std::uint32_t>& part = data.parts[it->second];
    if (std::find(part.begin(), part.end(), positionOf[i]) == part.end()) part.push_back(positionOf[i]);
  }
  // Largest first, so that small parts on a big one (windows on the body) can be recognised as
  // inside its silhouette.
  std::stable_sort(data.parts.begin(), data.parts.end(),
                   [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return data;
}

}  // namespace formations::render::detail
