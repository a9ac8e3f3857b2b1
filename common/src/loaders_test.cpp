#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"

namespace rtb {
namespace {

namespace fs = std::filesystem;

// A unit quad as one 4-vertex face: fan-triangulated into (0,1,2) and (0,2,3).
const char* kQuadGeo =
    "1\n4\n0 1 2 3\n"
    "0 0 0  1 0 0  1 1 0  0 1 0\n"
    "0 0 1  0 0 1  0 0 1  0 0 1\n"
    "0 0  1 0  1 1  0 1\n";

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

fs::path tempDir() {
  fs::path d = fs::temp_directory_path() / ("rtb_loaders_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

TEST(GeoLoader, ParsesAndFanTriangulates) {
  const Mesh m = parseGeo(kQuadGeo, "quad.geo");
  ASSERT_EQ(m.triangleCount(), 2u);
  EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(m.positions.size(), 4u);
  EXPECT_EQ(m.normals.size(), 6u);
  EXPECT_EQ(m.uvs[4], glm::vec2(1, 1));
  EXPECT_EQ(m.uvs[5], glm::vec2(0, 1));
}

TEST(GeoLoader, RejectsMalformedInputWithItsReason) {
  struct Case {
    const char* text;
    const char* expect;
  } cases[] = {
      {"", "face count"},
      {"abc", "face count"},
      {"-1", "positive"},
      {"99999999999", "exceeds"},
      {"2147483647 3 3", "exceeds"},
      {"1\n2\n0 1\n", "3 to 1024"},
      {"1\n3\n0 1\n", "shorter"},
      {"1\n3\n0 1 -4 0 0 0 0 0 0 0 0 0", "out of range"},
      {"1\n3\n0 1 2\n0 0 0 1 0 0\n", "too short"},
      {"1\n3\n0 1 2\n0 0 0 1 0 0 0 1 nan 0 0 1 0 0 1 0 0 1 0 0 1 0 1 1", "finite"},
      {"1\n3\n0 1 2\n0 0 0 1 0 0 0 1 0 0 0 1 0 0 1 0 0 1 0 0 1 0 1 x", "number"},
      {"1\n3\n0 1 5000000000\n", "out of range"},
  };
  for (const Case& c : cases) {
    const std::string e = errorOf([&] { parseGeo(c.text, "bad.geo"); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << "input: " << c.text << "\nerror: " << e;
    EXPECT_EQ(e.rfind("bad.geo", 0), 0u) << e;  // names the file first
  }
}

TEST(GeoLoader, ReportsTheLine) {
  const std::string e = errorOf([] { parseGeo("1\n3\nx 1 2\n", "f.geo"); });
  EXPECT_NE(e.find("f.geo:3:"), std::string::npos) << e;
}

TEST(ObjLoader, LoadsTrianglesNormalsAndUvs) {
  const fs::path p = tempDir() / "tri.obj";
  std::ofstream(p) << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                      "f 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/4/1 3/3/1\n";
  const Mesh m = loadObj(p.string());
  EXPECT_EQ(m.triangleCount(), 2u);
  EXPECT_EQ(m.normals.size(), 6u);
  EXPECT_EQ(m.uvs[3], glm::vec2(1, 0));
  const fs::path bad = tempDir() / "bad.obj";
  std::ofstream(bad) << "v 0 0 0\nv 1 0 0\nf 1 2 9\n";
  EXPECT_THROW(loadObj(bad.string()), Error);
  EXPECT_THROW(loadObj((tempDir() / "missing.obj").string()), Error);
}

TEST(MeshWriters, RoundTripThroughGeoAndObj) {
  const Scene s = makeBuiltinScene("pen-glass");
  for (const Mesh& m : s.meshes) {
    const Mesh g = parseGeo(geoText(m), "rt.geo");
    EXPECT_EQ(g.indices, m.indices);
    EXPECT_EQ(g.positions, m.positions);
    EXPECT_EQ(g.normals, m.normals);
    EXPECT_EQ(g.uvs, m.uvs);
    const Mesh o = parseObj(objText(m), "rt.obj");
    EXPECT_EQ(o.indices, m.indices);
    EXPECT_EQ(o.positions, m.positions);
    EXPECT_EQ(o.normals, m.normals);
    EXPECT_EQ(o.uvs, m.uvs);
  }
}

TEST(SceneJson, LoadsTheDocumentedExample) {
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const std::string json = R"({
    "name": "example",
    "camera": {"eye": [0, 1, 5], "target": [0, 0, 0], "fov": 40},
    "background": [0.2, 0.3, 0.4],
    "materials": {
      "floor": {"type": "diffuse", "albedo": [0.8, 0.8, 0.8], "pattern": {"type": "stripes", "angle": 45, "scale": 20}},
      "glass": {"type": "dielectric", "ior": 1.5},
      "chrome": {"type": "mirror", "tint": [0.9, 0.9, 0.9]}
    },
    "meshes": [
      {"file": "quad.geo", "material": "floor"},
      {"file": "quad.geo", "material": "glass", "smooth": false,
       "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0.5,2,1]}
    ],
    "lights": [{"type": "distant", "direction": [0, -1, -1], "intensity": 2},
               {"type": "point", "position": [0, 3, 0], "color": [1, 0.9, 0.8], "intensity": 100}],
    "render": {"width": 64, "height": 48, "spp": 4, "max_depth": 5, "bias": 0.01, "offset": "robust"}
  })";
  std::ofstream(d / "scene.json") << json;
  const Scene s = loadScene((d / "scene.json").string());
  EXPECT_EQ(s.name, "example");
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.materials[s.meshes[1].material].type, MaterialType::Dielectric);
  EXPECT_FALSE(s.materials[s.meshes[1].material].castsShadow);
  // Row-vector convention: translation in the last row of the 16 numbers.
  EXPECT_EQ(glm::vec3(s.meshes[1].objectToWorld * glm::vec4(0, 0, 0, 1)), glm::vec3(0, 0.5f, 2));
  EXPECT_NEAR(glm::length(s.lights[0].direction), 1.0f, 1e-6f);
  EXPECT_EQ(s.lights[1].type, LightType::Point);
  EXPECT_EQ(s.settings.width, 64u);
  EXPECT_EQ(s.settings.offset, OffsetMode::Robust);
  EXPECT_EQ(s.materials[s.meshes[0].material].name, "floor");
  EXPECT_EQ(s.materials[s.meshes[0].material].pattern, Pattern::Stripes);
}

TEST(SceneJson, RejectsBadDocumentsNamingTheField) {
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const std::string base = R"("camera": {"eye": [0,1,5], "target": [0,0,0]}, "materials": {"m": {}})";
  struct Case {
    std::string json, expect;
  } cases[] = {
      {"{", "invalid JSON"},
      {"[]", "expected an object"},
      {"{" + base + "}", "meshes"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "nope"}]})", "unknown material 'nope'"},
      {"{" + base + R"(, "meshes": [{"file": "missing.geo", "material": "m"}]})", "cannot open"},
      {"{" + base + R"(, "meshes": [{"file": "quad.txt", "material": "m"}]})", ".geo or .obj"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m", "transform": [1,2]}]})", "16 numbers"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "render": {"spp": 0}})", "render.spp"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "render": {"width": -5}})", "render.width"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "lights": [{"direction": [0,0,0]}]})", "zero"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "lights": [{"type": "area"}]})", "'area'"},
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "colour": 1})", "unknown key 'colour'"},
      {R"({"materials": {"m": {}}, "meshes": [{"file": "quad.geo", "material": "m"}]})", "camera"},
  };
  for (const Case& c : cases) {
    std::ofstream(d / "bad.json") << c.json;
    const std::string e = errorOf([&] { loadScene((d / "bad.json").string()); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << "json: " << c.json << "\nerror: " << e;
  }
}

TEST(LoadScene, AcceptsBuiltinsAndBareMeshes) {
  EXPECT_EQ(loadScene("pen-glass").name, "pen-glass");
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const Scene s = loadScene((d / "quad.geo").string());
  EXPECT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.lights.size(), 1u);
  EXPECT_THROW(loadScene("something.xyz"), Error);
}

}  // namespace
}  // namespace rtb
