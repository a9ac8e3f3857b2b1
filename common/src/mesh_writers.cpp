#include <cstdio>
#include <sstream>

#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

// Shortest text that reads back as the same float.
std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", double(v));
  return buf;
}

}  // namespace

std::string geoText(const Mesh& m) {
  std::ostringstream o;
  const std::size_t tris = m.triangleCount();
  o << tris << "\n";
  for (std::size_t t = 0; t < tris; ++t) o << (t ? " " : "") << 3;
  o << "\n";
  for (std::size_t k = 0; k < m.indices.size(); ++k) o << (k ? " " : "") << m.indices[k];
  o << "\n";
  // .geo stores positions for indices 0..max: all of them.
  for (const glm::vec3& p : m.positions) o << num(p.x) << " " << num(p.y) << " " << num(p.z) << "\n";
  for (std::size_t k = 0; k < m.indices.size(); ++k) {
    const glm::vec3 n = m.normals.empty() ? glm::vec3(0, 0, 1) : m.normals[k];
    o << num(n.x) << " " << num(n.y) << " " << num(n.z) << "\n";
  }
  for (std::size_t k = 0; k < m.indices.size(); ++k) {
    const glm::vec2 uv = m.uvs.empty() ? glm::vec2(0) : m.uvs[k];
    o << num(uv.x) << " " << num(uv.y) << "\n";
  }
  return o.str();
}

std::string objText(const Mesh& m) {
  std::ostringstream o;
  o << "# written by rtbench\n";
  for (const glm::vec3& p : m.positions) o << "v " << num(p.x) << " " << num(p.y) << " " << num(p.z) << "\n";
  for (const glm::vec3& n : m.normals) o << "vn " << num(n.x) << " " << num(n.y) << " " << num(n.z) << "\n";
  for (const glm::vec2& uv : m.uvs) o << "vt " << num(uv.x) << " " << num(uv.y) << "\n";
  for (std::size_t t = 0; t < m.triangleCount(); ++t) {
    o << "f";
    for (std::size_t k = 3 * t; k < 3 * t + 3; ++k) {
      o << " " << m.indices[k] + 1;
      if (!m.uvs.empty() || !m.normals.empty()) o << "/" << (m.uvs.empty() ? "" : std::to_string(k + 1));
      if (!m.normals.empty()) o << "/" << k + 1;
    }
    o << "\n";
  }
  return o.str();
}

}  // namespace rtb
