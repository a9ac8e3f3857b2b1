#include <gtest/gtest.h>

#include <cmath>

#include "rtb/error.h"
#include "rtb/scene.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

Scene oneTriangle() {
  Scene s;
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.indices = {0, 1, 2};
  s.meshes.push_back(m);
  s.materials.push_back(Material{});
  return s;
}

TEST(Scene, ValidationNamesTheProblem) {
  EXPECT_NO_THROW(validateScene(oneTriangle(), "t"));
  Scene s = oneTriangle();
  s.meshes[0].indices[2] = 7;
  EXPECT_THROW(
      {
        try {
          validateScene(s, "t");
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("vertex index 7"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  s = oneTriangle();
  s.meshes[0].positions[1].y = NAN;
  EXPECT_THROW(validateScene(s, "t"), Error);
  s = oneTriangle();
  s.meshes[0].material = 3;
  EXPECT_THROW(validateScene(s, "t"), Error);
  s = oneTriangle();
  s.meshes.clear();
  EXPECT_THROW(validateScene(s, "t"), Error);
  s = oneTriangle();
  s.lights.push_back(Light{LightType::Distant, {0, -2, 0}});
  EXPECT_THROW(validateScene(s, "t"), Error);  // not a unit vector
  s = oneTriangle();
  s.materials[0].type = MaterialType::Dielectric;
  s.materials[0].ior = NAN;
  EXPECT_THROW(validateScene(s, "t"), Error);
}

TEST(Scene, FlattenAppliesTransformsToPointsAndNormals) {
  Scene s = oneTriangle();
  s.meshes[0].normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  s.meshes[0].objectToWorld =
      glm::mat4(glm::vec4(2, 0, 0, 0), glm::vec4(0, 1, 0, 0), glm::vec4(0, 0, 1, 0), glm::vec4(5, 6, 7, 1));
  const FlatScene f = flatten(s);
  ASSERT_EQ(f.triangleCount(), 1u);
  EXPECT_EQ(f.p[1], glm::vec3(7, 6, 7));
  EXPECT_EQ(f.n[0], glm::vec3(0, 0, 1));
  EXPECT_EQ(f.meshFirstTri, (std::vector<std::uint32_t>{0, 1}));
}

TEST(Scene, FlatShadedFaceNormalFollowsTheGivenNormals) {
  Scene s = oneTriangle();  // counter-clockwise in xy: winding normal +z
  s.meshes[0].normals = {{0, 0, -1}, {0, 0, -1}, {0, 0, -1}};
  s.meshes[0].smooth = false;
  EXPECT_EQ(flatten(s).n[0], glm::vec3(0, 0, -1));
}

TEST(SceneFeatures, BuiltinScenesReportWhatTheyUse) {
  const SceneFeatures pg = analyzeScene(makeBuiltinScene("pen-glass"));
  EXPECT_TRUE(pg.diffuse && pg.stripes && pg.dielectric && pg.distantLight);
  EXPECT_FALSE(pg.mirror || pg.pointLight);
  EXPECT_EQ(pg.deepestRecursion, SceneFeatures::kUnboundedDepth);
  EXPECT_LT(pg.shadowCasterTriangles, pg.triangles);  // the glass casts no shadow

  const SceneFeatures sl = analyzeScene(makeBuiltinScene("still-life"));
  EXPECT_FALSE(sl.specular());
  EXPECT_EQ(sl.deepestRecursion, 0u);
  EXPECT_TRUE(sl.distantLight && sl.pointLight);

  const SceneFeatures mb = analyzeScene(makeBuiltinScene("mirror-box"));
  EXPECT_TRUE(mb.mirror);
  EXPECT_FALSE(mb.lights() || mb.diffuse);
  EXPECT_FALSE(analyzeScene(makeBuiltinScene("glasses")).mirror);
  const SceneFeatures mt = analyzeScene(makeBuiltinScene("metal"));
  EXPECT_TRUE(mt.conductor && mt.specular() && mt.diffuse);
  EXPECT_FALSE(mt.mirror || mt.dielectric || pg.conductor || sl.conductor || mb.conductor);
  EXPECT_EQ(mt.deepestRecursion, SceneFeatures::kUnboundedDepth);
  EXPECT_NE(mt.describe().find("conductor"), std::string::npos) << mt.describe();
  for (const auto& b : builtinScenes()) {  // the flattened scene gives the same answer
    const Scene s = makeBuiltinScene(b.name);
    EXPECT_EQ(analyzeScene(flatten(s)).describe(), analyzeScene(s).describe()) << b.name;
  }
}

TEST(BuiltinScenes, TessellationScalesTheTriangleCount) {
  const std::size_t t1 = analyzeScene(makeBuiltinScene("pen-glass")).triangles;
  const std::size_t t4 = analyzeScene(makeBuiltinScene("pen-glass:tess=4")).triangles;
  EXPECT_GE(t1, 2000u);
  EXPECT_LE(t1, 8000u);
  EXPECT_GT(double(t4) / double(t1), 12.0);  // ~ tess^2
  EXPECT_LT(double(t4) / double(t1), 17.0);
  EXPECT_THROW(makeBuiltinScene("pen-glass:tess=0"), Error);
  EXPECT_THROW(makeBuiltinScene("pen-glass:tess=x"), Error);
  EXPECT_THROW(makeBuiltinScene("pen-glass:size=2"), Error);
  EXPECT_THROW(makeBuiltinScene("no-such-scene"), Error);
}

// wall= and lift= reshape pen-glass's glass only: its wall spans radii 2 - wall to 2 and its lowest
// point sits at y = lift in world space (lift 0: on the floor plane y = 0, coincident surfaces).
TEST(BuiltinScenes, PenGlassWallAndLiftShapeTheGlass) {
  auto glassOf = [](const Scene& s) -> const Mesh& {
    for (const Mesh& m : s.meshes)
      if (m.name == "glass") return m;
    throw Error("no glass");
  };
  for (float wall : {0.2f, 0.002f, 1e-5f}) {
    for (float lift : {0.01f, 0.0f}) {
      const std::string spec = "pen-glass:wall=" + std::to_string(wall) + ",lift=" + std::to_string(lift);
      SCOPED_TRACE(spec);
      const Scene s = makeBuiltinScene(spec);
      const Mesh& g = glassOf(s);
      float minR = 1e9f, maxR = 0, minY = 1e9f;
      for (const glm::vec3& p : g.positions) {
        const glm::vec3 w = glm::vec3(g.objectToWorld * glm::vec4(p, 1.0f));
        const float r = std::hypot(p.x, p.z);
        // Between the inner bottom (y 0.3) and the rim (y 5) there are only wall vertices.
        if (p.y > 0.31f && p.y < 4.99f) minR = std::min(minR, r), maxR = std::max(maxR, r);
        minY = std::min(minY, w.y);
      }
      EXPECT_NEAR(maxR, 2.0f, 1e-6f);
      EXPECT_NEAR(maxR - minR, std::stof(std::to_string(wall)), 1e-6f);
      EXPECT_EQ(minY, std::stof(std::to_string(lift)));
    }
  }
  // The defaults are the plain scene, bit for bit.
  const Scene a = makeBuiltinScene("pen-glass"), b = makeBuiltinScene("pen-glass:wall=0.2,lift=0.01");
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (std::size_t k = 0; k < a.meshes.size(); ++k) {
    EXPECT_EQ(a.meshes[k].positions, b.meshes[k].positions);
    EXPECT_EQ(a.meshes[k].objectToWorld, b.meshes[k].objectToWorld);
  }
  EXPECT_THROW(makeBuiltinScene("pen-glass:wall=0"), Error);
  EXPECT_THROW(makeBuiltinScene("pen-glass:wall=2"), Error);
  EXPECT_THROW(makeBuiltinScene("pen-glass:lift=-1"), Error);
  EXPECT_THROW(makeBuiltinScene("pen-glass:lift=nan"), Error);
  EXPECT_THROW(makeBuiltinScene("mirror-box:wall=0.1"), Error);
}

TEST(BuiltinScenes, AllAreValidWithTheLessonDefaults) {
  for (const auto& b : builtinScenes()) {
    const Scene s = makeBuiltinScene(b.name);
    EXPECT_NO_THROW(validateScene(s, b.name));
    EXPECT_EQ(s.settings.width, 1024u);
    EXPECT_EQ(s.settings.height, 747u);
    EXPECT_EQ(s.settings.maxDepth, 10u);
    EXPECT_FLOAT_EQ(s.settings.bias, 0.001f);
  }
  const Scene pg = makeBuiltinScene("pen-glass");
  EXPECT_FLOAT_EQ(pg.camera.fovDeg, 36.87f);
  EXPECT_EQ(pg.background, glm::vec3(0.235294f, 0.67451f, 0.843137f));
}

}  // namespace
}  // namespace rtb
