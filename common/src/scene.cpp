#include "rtb/scene.h"

#include <cmath>
#include <sstream>

#include "rtb/error.h"
#include "rtb/shading.h"

namespace rtb {
namespace {

bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
// The coordinate limit of every engine (rtb/scene.h, kMaxCoordinate): checked for vertices in
// object and world space, the camera and point lights.
bool bounded(glm::vec3 v) {
  return std::abs(v.x) <= kMaxCoordinate && std::abs(v.y) <= kMaxCoordinate && std::abs(v.z) <= kMaxCoordinate;
}
bool finite(glm::vec2 v) { return std::isfinite(v.x) && std::isfinite(v.y); }
bool finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

const char* const kLimit = "1e12";

}  // namespace

glm::vec2 stripeCosSin(const Material& m) {
  const double a = double(m.stripeAngleDeg) * kPi / 180.0;
  return {float(std::cos(a)), float(std::sin(a))};
}

void validateScene(const Scene& s, const std::string& where) {
  auto fail = [&](const std::string& what) { throw Error(where + ": " + what); };
  if (s.meshes.empty()) fail("scene has no meshes");
  if (s.materials.empty()) fail("scene has no materials");
  std::size_t tris = 0;
  for (std::size_t mi = 0; mi < s.meshes.size(); ++mi) {
    const Mesh& m = s.meshes[mi];
    const std::string name = "mesh " + std::to_string(mi) + (m.name.empty() ? "" : " '" + m.name + "'");
    if (m.indices.size() % 3 != 0)
      fail(name + ": index count " + std::to_string(m.indices.size()) + " is not a multiple of 3");
    if (m.material >= s.materials.size())
      fail(name + ": material index " + std::to_string(m.material) + " out of range");
    for (std::size_t k = 0; k < m.indices.size(); ++k)
      if (m.indices[k] >= m.positions.size())
        fail(name + ": vertex index " + std::to_string(m.indices[k]) + " at position " + std::to_string(k) +
             " is out of range (" + std::to_string(m.positions.size()) + " vertices)");
    for (std::size_t k = 0; k < m.positions.size(); ++k)
      if (!finite(m.positions[k]))
        fail(name + ": vertex " + std::to_string(k) + " is not finite");
      else if (!bounded(m.positions[k]))
        fail(name + ": vertex " + std::to_string(k) + " is beyond +-" + kLimit);
    if (!m.normals.empty() && m.normals.size() != m.indices.size())
      fail(name + ": " + std::to_string(m.normals.size()) + " normals for " + std::to_string(m.indices.size()) +
           " face-vertices");
    for (std::size_t k = 0; k < m.normals.size(); ++k)
      if (!finite(m.normals[k])) fail(name + ": normal " + std::to_string(k) + " is not finite");
    if (!m.uvs.empty() && m.uvs.size() != m.indices.size())
      fail(name + ": " + std::to_string(m.uvs.size()) + " uvs for " + std::to_string(m.indices.size()) +
           " face-vertices");
    for (std::size_t k = 0; k < m.uvs.size(); ++k)
      if (!finite(m.uvs[k])) fail(name + ": uv " + std::to_string(k) + " is not finite");
    if (!finite(m.objectToWorld)) fail(name + ": transform is not finite");
    // Engines trace the transformed vertices (flatten() computes them in float, as here).
    for (std::size_t k = 0; k < m.positions.size(); ++k) {
      const glm::vec3 w = glm::vec3(m.objectToWorld * glm::vec4(m.positions[k], 1.0f));
      if (!finite(w) || !bounded(w))
        fail(name + ": vertex " + std::to_string(k) + " is beyond +-" + kLimit + " once transformed to world space");
    }
    tris += m.triangleCount();
  }
  if (tris == 0) fail("scene has no triangles");
  if (tris > 0xfffffff0u / 3) fail("scene has too many triangles (" + std::to_string(tris) + ")");
  for (const Material& m : s.materials) {
    if (!finite(m.albedo) || m.albedo.x < 0 || m.albedo.y < 0 || m.albedo.z < 0)
      fail("material '" + m.name + "': albedo must be finite and non-negative");
    if (m.type == MaterialType::Dielectric && !(std::isfinite(m.ior) && m.ior > 0))
      fail("material '" + m.name + "': ior must be a finite positive number");
    if (m.type == MaterialType::Conductor &&
        !(finite(m.eta) && finite(m.k) && glm::all(glm::greaterThan(m.eta, glm::vec3(0))) &&
          glm::all(glm::greaterThan(m.k, glm::vec3(0)))))
      fail("material '" + m.name + "': a conductor's eta and k must be finite and positive");
    if (m.pattern == Pattern::Stripes && !(std::isfinite(m.stripeScale) && std::isfinite(m.stripeAngleDeg)))
      fail("material '" + m.name + "': stripes angle and scale must be finite");
  }
  for (std::size_t li = 0; li < s.lights.size(); ++li) {
    const Light& l = s.lights[li];
    const std::string name = "light " + std::to_string(li);
    if (!finite(l.color) || !std::isfinite(l.intensity) || l.intensity < 0)
      fail(name + ": colour and intensity must be finite and non-negative");
    if (l.type == LightType::Distant) {
      float len = glm::length(l.direction);
      if (!std::isfinite(len) || std::abs(len - 1.0f) > 1e-3f) fail(name + ": direction must be a unit vector");
    } else if (!finite(l.position)) {
      fail(name + ": position is not finite");
    } else if (!bounded(l.position)) {
      fail(name + ": position is beyond +-" + kLimit);
    }
  }
  if (!finite(s.camera.cameraToWorld)) fail("camera transform is not finite");
  // The camera position is every primary ray's origin, and its axes scale every direction.
  const glm::mat4& c = s.camera.cameraToWorld;
  if (!bounded(glm::vec3(c[3]))) fail("camera position is beyond +-" + std::string(kLimit));
  if (!bounded(glm::vec3(c[0])) || !bounded(glm::vec3(c[1])) || !bounded(glm::vec3(c[2])))
    fail("camera transform's axes are beyond +-" + std::string(kLimit));
  if (!(s.camera.fovDeg > 0 && s.camera.fovDeg < 180)) fail("camera fov must be in (0, 180) degrees");
  if (!finite(s.background)) fail("background is not finite");
}

FlatScene flatten(const Scene& s) {
  FlatScene f;
  std::size_t tris = 0;
  for (const Mesh& m : s.meshes) tris += m.triangleCount();
  f.p.reserve(tris * 3), f.n.reserve(tris * 3), f.uv.reserve(tris * 3), f.triMesh.reserve(tris);
  for (std::uint32_t mi = 0; mi < s.meshes.size(); ++mi) {
    const Mesh& m = s.meshes[mi];
    f.meshFirstTri.push_back(std::uint32_t(f.triMesh.size()));
    f.meshMaterial.push_back(m.material);
    const glm::mat3 normalMatrix = glm::transpose(glm::inverse(glm::mat3(m.objectToWorld)));
    for (std::size_t t = 0; t < m.triangleCount(); ++t) {
      glm::vec3 w[3];
      for (int k = 0; k < 3; ++k)
        w[k] = glm::vec3(m.objectToWorld * glm::vec4(m.positions[m.indices[3 * t + k]], 1.0f));
      glm::vec3 face = glm::cross(w[1] - w[0], w[2] - w[0]);
      float len = glm::length(face);
      face = len > 0 ? face / len : glm::vec3(0, 0, 1);
      if (!m.normals.empty()) {
        // A flat-shaded mesh with normals: its face normal takes the side the given normals point
        // to (winding order alone does not say which side is out).
        glm::vec3 given = normalMatrix * (m.normals[3 * t] + m.normals[3 * t + 1] + m.normals[3 * t + 2]);
        if (glm::dot(given, face) < 0) face = -face;
      }
      for (int k = 0; k < 3; ++k) {
        f.p.push_back(w[k]);
        glm::vec3 n = face;
        if (m.smooth && !m.normals.empty()) {
          glm::vec3 t3 = normalMatrix * m.normals[3 * t + k];
          float l = glm::length(t3);
          if (l > 0 && std::isfinite(l)) n = t3 / l;
        }
        f.n.push_back(n);
        f.uv.push_back(m.uvs.empty() ? glm::vec2(0) : m.uvs[3 * t + k]);
      }
      f.triMesh.push_back(mi);
    }
  }
  f.meshFirstTri.push_back(std::uint32_t(f.triMesh.size()));
  f.materials = s.materials;
  f.lights = s.lights;
  const glm::mat4& c = s.camera.cameraToWorld;
  f.camPos = glm::vec3(c[3]);
  f.camRight = glm::vec3(c[0]);
  f.camUp = glm::vec3(c[1]);
  f.camBack = glm::vec3(c[2]);
  f.fovDeg = s.camera.fovDeg;
  f.background = s.background;
  return f;
}

namespace {

// Shared by both analyzeScene overloads: meshes as (material, triangle count) pairs.
template <class MeshAt>
SceneFeatures analyze(std::size_t meshes, const MeshAt& meshAt, const std::vector<Material>& materials,
                      const std::vector<Light>& lights) {
  SceneFeatures f;
  for (std::size_t mi = 0; mi < meshes; ++mi) {
    const auto [material, triangles] = meshAt(mi);
    if (triangles == 0) continue;
    const Material& mat = materials[material];
    f.triangles += triangles;
    switch (mat.type) {
      case MaterialType::Diffuse:
        f.diffuse = true;
        if (mat.pattern == Pattern::Stripes) f.stripes = true;
        break;
      case MaterialType::Mirror:
        f.mirror = true;
        break;
      case MaterialType::Dielectric:
        f.dielectric = true;
        break;
      case MaterialType::Conductor:
        f.conductor = true;
        break;
    }
    if (mat.castsShadow) {
      f.shadowCasters = true;
      f.shadowCasterTriangles += triangles;
    }
  }
  for (const Light& l : lights) (l.type == LightType::Distant ? f.distantLight : f.pointLight) = true;
  f.deepestRecursion = f.specular() ? SceneFeatures::kUnboundedDepth : 0;
  return f;
}

}  // namespace

SceneFeatures analyzeScene(const Scene& s) {
  return analyze(
      s.meshes.size(),
      [&](std::size_t m) {
        return std::pair<std::uint32_t, std::size_t>(s.meshes[m].material, s.meshes[m].triangleCount());
      },
      s.materials, s.lights);
}

SceneFeatures analyzeScene(const FlatScene& s) {
  return analyze(
      s.meshMaterial.size(),
      [&](std::size_t m) {
        return std::pair<std::uint32_t, std::size_t>(s.meshMaterial[m], s.meshFirstTri[m + 1] - s.meshFirstTri[m]);
      },
      s.materials, s.lights);
}

bool SceneFeatures::uses(unsigned featureId) const {
  const SceneFeatures& f = *this;
  switch (featureId) {
#define RTB_FEATURE_CASE(name, id, test) \
  case id:                               \
    return test;
    RTB_SCENE_FEATURES(RTB_FEATURE_CASE)
#undef RTB_FEATURE_CASE
  }
  return false;
}

std::string SceneFeatures::describe() const {
  std::ostringstream o;
  std::string sep;
  auto add = [&](bool on, const char* what) {
    if (on) o << sep << what, sep = "+";
  };
  add(diffuse, "diffuse");
  add(stripes, "stripes");
  add(mirror, "mirror");
  add(dielectric, "dielectric");
  add(conductor, "conductor");
  if (sep.empty()) o << "no materials";
  o << "; lights: ";
  sep.clear();
  add(distantLight, "distant");
  add(pointLight, "point");
  if (!lights()) o << "none";
  o << "; shadow casters: " << shadowCasterTriangles << "/" << triangles << " triangles";
  o << "; deepest recursion: "
    << (deepestRecursion == kUnboundedDepth ? std::string("max_depth") : std::to_string(deepestRecursion));
  return o.str();
}

}  // namespace rtb
