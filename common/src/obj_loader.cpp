// Wavefront OBJ through Debian's tinyobjloader; every shape merged into one mesh.
#include <tiny_obj_loader.h>

#include <cmath>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace rtb {

std::string readTextFile(const std::string& path, std::size_t maxBytes);

Mesh loadObj(const std::string& path) { return parseObj(readTextFile(path, std::size_t(4) << 30), path); }

Mesh parseObj(const std::string& text, const std::string& path) {
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = "";
  tinyobj::ObjReader reader;
  if (!reader.ParseFromString(text, "", config)) {
    std::string err = reader.Error();
    while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
    for (char& c : err)
      if (c == '\n') c = ' ';
    throw Error(path + ": " + (err.empty() ? "cannot parse OBJ" : err));
  }
  const auto& attrib = reader.GetAttrib();
  Mesh m;
  m.name = path;
  const std::size_t nv = attrib.vertices.size() / 3;
  m.positions.resize(nv);
  for (std::size_t k = 0; k < nv; ++k) {
    m.positions[k] = {attrib.vertices[3 * k], attrib.vertices[3 * k + 1], attrib.vertices[3 * k + 2]};
    if (!std::isfinite(m.positions[k].x) || !std::isfinite(m.positions[k].y) || !std::isfinite(m.positions[k].z))
      throw Error(path + ": vertex " + std::to_string(k + 1) + " is not finite");
  }
  bool haveNormals = !attrib.normals.empty(), haveUv = !attrib.texcoords.empty();
  for (const auto& shape : reader.GetShapes()) {
    for (std::size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f)
      if (shape.mesh.num_face_vertices[f] != 3) throw Error(path + ": face with fewer than 3 vertices");
    for (const auto& id : shape.mesh.indices) {
      if (id.vertex_index < 0 || std::size_t(id.vertex_index) >= nv)
        throw Error(path + ": vertex index " + std::to_string(id.vertex_index + 1) + " out of range (" +
                    std::to_string(nv) + " vertices)");
      if (haveNormals && (id.normal_index < 0 || std::size_t(id.normal_index) * 3 + 2 >= attrib.normals.size()))
        haveNormals = false;
      if (haveUv && (id.texcoord_index < 0 || std::size_t(id.texcoord_index) * 2 + 1 >= attrib.texcoords.size()))
        haveUv = false;
    }
  }
  for (const auto& shape : reader.GetShapes()) {
    for (const auto& id : shape.mesh.indices) {
      m.indices.push_back(std::uint32_t(id.vertex_index));
      if (haveNormals)
        m.normals.push_back({attrib.normals[3 * id.normal_index], attrib.normals[3 * id.normal_index + 1],
                             attrib.normals[3 * id.normal_index + 2]});
      if (haveUv) m.uvs.push_back({attrib.texcoords[2 * id.texcoord_index], attrib.texcoords[2 * id.texcoord_index + 1]});
    }
  }
  if (!haveNormals) m.normals.clear(), m.smooth = false;
  if (!haveUv) m.uvs.clear();
  if (m.indices.empty()) throw Error(path + ": no faces");
  return m;
}

}  // namespace rtb
