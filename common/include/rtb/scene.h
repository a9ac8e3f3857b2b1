// The scene model of DESIGN §2 (meshes, materials, lights, camera, background, render settings)
// and its flattened, world-space form that every engine traces.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "../../shading/scene_features.glsl.h"

namespace rtb {

#define RTB_MATERIAL_ENUM(name, id, json) name = id,
enum class MaterialType : std::uint32_t { RTB_MATERIAL_TYPES(RTB_MATERIAL_ENUM) };
#undef RTB_MATERIAL_ENUM
enum class Pattern : std::uint32_t { None = 0, Stripes = 1 };

struct Material {
  std::string name;
  MaterialType type = MaterialType::Diffuse;
  glm::vec3 albedo{0.18f};  // diffuse albedo, or mirror tint
  Pattern pattern = Pattern::None;
  float stripeAngleDeg = 45.0f;
  float stripeScale = 20.0f;
  float ior = 1.5f;
  bool castsShadow = true;  // false by default for dielectrics (set by the loaders)
  using vec3 = glm::vec3;   // the type names of RTB_MATERIAL_PARAMS
#define RTB_MATERIAL_MEMBER(type, name, def) type name{def};
  RTB_MATERIAL_PARAMS(RTB_MATERIAL_MEMBER)
#undef RTB_MATERIAL_MEMBER
};

// cos and sin of the stripes angle, computed once in double and rounded to float, so every engine
// (CPU or GPU) uses the same two numbers.
glm::vec2 stripeCosSin(const Material& m);

enum class LightType : std::uint32_t { Distant = 0, Point = 1 };

struct Light {
  LightType type = LightType::Distant;
  glm::vec3 direction{0.0f, -1.0f, 0.0f};  // distant: travel direction of the light (normalized)
  glm::vec3 position{0.0f};                // point
  glm::vec3 color{1.0f};
  float intensity = 1.0f;
};

// A triangle mesh in object space. normals and uvs are per face-vertex (3 per triangle) so that
// both per-vertex (smoothed) and per-face data fit; empty means "compute face normals / zero uv".
struct Mesh {
  std::string name;
  std::vector<glm::vec3> positions;
  std::vector<std::uint32_t> indices;  // 3 per triangle, into positions
  std::vector<glm::vec3> normals;      // 3 per triangle, or empty
  std::vector<glm::vec2> uvs;          // 3 per triangle, or empty
  glm::mat4 objectToWorld{1.0f};       // column-vector convention (GLM): p' = M * p
  std::uint32_t material = 0;          // index into Scene::materials
  bool smooth = true;                  // interpolate normals; false: geometric face normal
  std::size_t triangleCount() const { return indices.size() / 3; }
};

struct Camera {
  glm::mat4 cameraToWorld{1.0f};  // column-vector convention; the camera looks down -z
  float fovDeg = 36.87f;          // vertical field of view
};

enum class OffsetMode : std::uint32_t { Bias = 0, Robust = 1 };

// Pixels [x0, x1) x [y0, y1) of an image, as pbrt's --pixelbounds. All zero: the whole image.
struct PixelBounds {
  std::uint32_t x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  bool whole() const { return x1 == 0 && y1 == 0; }
  std::uint32_t width() const { return x1 - x0; }
  std::uint32_t height() const { return y1 - y0; }
  double pixels() const { return double(x1 - x0) * (y1 - y0); }
  bool operator==(const PixelBounds&) const = default;
};

struct RenderSettings {
  std::uint32_t width = 1024;
  std::uint32_t height = 747;
  std::uint32_t spp = 1;
  std::uint32_t maxDepth = 10;
  float bias = 0.001f;
  std::uint32_t seed = 0;
  OffsetMode offset = OffsetMode::Bias;
  // The window of the width x height image to render (--crop): its pixels get exactly the rays
  // they get in the whole render (pixel index, seeds and jitter of the full image); the image
  // returned is the window's size. Whole by default.
  PixelBounds crop;
};

// The pixels a render of `s` traces: s.crop, or the whole image.
inline PixelBounds renderWindow(const RenderSettings& s) {
  return s.crop.whole() ? PixelBounds{0, s.width, 0, s.height} : s.crop;
}

struct Scene {
  std::string name;
  std::vector<Mesh> meshes;
  std::vector<Material> materials;
  std::vector<Light> lights;
  Camera camera;
  glm::vec3 background{0.235294f, 0.67451f, 0.843137f};
  RenderSettings settings;  // the scene's defaults; front ends override field by field
  // What the loader accepted but a user would want to know (e.g. stripes on a mesh without texture
  // coordinates); front ends print them, one line each.
  std::vector<std::string> warnings;
};

// The largest coordinate (object or world space, camera, point lights) any engine is given. Float
// intersection tests multiply three coordinate differences (Moeller-Trumbore's t = e2.(tv x e1)/det,
// the watertight test's e0*az): with coordinates up to 1e12 each difference is at most 2e12 and the
// sum of six such products, ~5e37, stays below float's 3.4e38. From ~4e12 (measured) the float naive
// engine silently misses triangles that double, Embree and Vulkan still draw, and from ~1.8e18
// Embree aborts on its ray-validity assertion.
constexpr float kMaxCoordinate = 1e12f;

// Checks the invariants every engine relies on (indices in range, finite numbers within
// kMaxCoordinate, valid material references, at least one triangle, normalized light directions). Throws rtb::Error
// naming the first problem, prefixed by `where` (a file name or scene name).
void validateScene(const Scene& scene, const std::string& where);

// The world-space triangle soup all engines trace: one flat array per attribute, three entries per
// triangle (vertex 0, 1, 2), plus the mesh each triangle came from. Positions are float in every
// engine (the double-precision engine converts them exactly), so engines differ only in arithmetic.
struct FlatScene {
  std::vector<glm::vec3> p;                 // 3 per triangle, world space
  std::vector<glm::vec3> n;                 // 3 per triangle, world space, normalized (face normal when !smooth)
  std::vector<glm::vec2> uv;                // 3 per triangle
  std::vector<std::uint32_t> triMesh;       // mesh index of each triangle
  std::vector<std::uint32_t> meshFirstTri;  // first triangle of each mesh (size meshes + 1)
  std::vector<std::uint32_t> meshMaterial;
  std::vector<Material> materials;
  std::vector<Light> lights;
  glm::vec3 camPos{0}, camRight{1, 0, 0}, camUp{0, 1, 0}, camBack{0, 0, 1};
  float fovDeg = 36.87f;
  glm::vec3 background{0};
  std::size_t triangleCount() const { return triMesh.size(); }
  bool castsShadow(std::uint32_t tri) const { return materials[meshMaterial[triMesh[tri]]].castsShadow; }
  const Material& materialOf(std::uint32_t tri) const { return materials[meshMaterial[triMesh[tri]]]; }
};

FlatScene flatten(const Scene& scene);

// "Model only what a scene requires": what a scene uses, for engines to specialize on and for the
// harness to report.
struct SceneFeatures {
  bool diffuse = false, mirror = false, dielectric = false, conductor = false, stripes = false;
  bool distantLight = false, pointLight = false;
  bool shadowCasters = false;  // any triangle that casts shadows
  std::size_t triangles = 0, shadowCasterTriangles = 0;
  // The deepest recursion the scene can produce: 0 with no mirror, dielectric or conductor (primary rays only),
  // otherwise unbounded (kUnboundedDepth): the render's max_depth is the only limit.
  std::uint32_t deepestRecursion = 0;
  static constexpr std::uint32_t kUnboundedDepth = 0xffffffffu;
  bool specular() const { return mirror || dielectric || conductor; }
  bool lights() const { return distantLight || pointLight; }
  bool uses(unsigned featureId) const;  // the test of the feature of that id in RTB_SCENE_FEATURES
  std::string describe() const;         // one line, e.g. "diffuse+stripes, dielectric; distant light; ..."
};

// The features engines compile out (common/shading/scene_features.glsl.h), ids 0 to count - 1.
inline constexpr unsigned kSceneFeatureCount = 0u RTB_SCENE_FEATURES(RTB_FEATURE_PLUS_ONE);

SceneFeatures analyzeScene(const Scene& scene);
SceneFeatures analyzeScene(const FlatScene& scene);  // the same answer for flatten(scene)

}  // namespace rtb
