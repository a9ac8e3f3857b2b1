#include <gtest/gtest.h>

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
  EXPECT_THROW({
    try { validateScene(s, "t"); } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("vertex index 7"), std::string::npos) << e.what();
      throw;
    }
  }, Error);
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
  s.meshes[0].objectToWorld = glm::mat4(glm::vec4(2, 0, 0, 0), glm::vec4(0, 1, 0, 0), glm::vec4(0, 0, 1, 0), glm::vec4(5, 6, 7, 1));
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
