#include <gtest/gtest.h>

#include <sys/stat.h>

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

// docs/cli.md "Errors and defaults": a syntax error is placed by line and column.
TEST(SceneJson, SyntaxErrorGivesLineAndColumn) {
  const fs::path d = tempDir();
  const std::string path = (d / "syntax.json").string();
  std::ofstream(path) << "{\n  \"name\": \"x\",\n  \"camera\": }\n";
  EXPECT_EQ(errorOf([&] { loadScene(path); }),
            path +
                ": invalid JSON at line 3, column 13: syntax error while parsing value - unexpected '}'; "
                "expected '[', '{', or a literal");
  std::ofstream(path) << "{";  // the end of the file: the column after the last character
  EXPECT_EQ(errorOf([&] { loadScene(path); }).substr(0, path.size() + 36),
            path + ": invalid JSON at line 1, column 2: ");
}

// docs/robustness.md: a file that cannot be opened says why (the errno text).
TEST(SceneJson, MissingFileGivesTheReason) {
  const std::string path = (tempDir() / "absent.json").string();
  EXPECT_EQ(errorOf([&] { loadScene(path); }), path + ": cannot open file: No such file or directory");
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
      {"{" + base + R"(, "meshes": [{"file": "quad.geo", "material": "m"}], "lights": [{"direction": [0,0,0]}]})",
       "zero"},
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

// docs/robustness.md, second round: what the OBJ reader used to accept, wrap or misreport.
TEST(ObjLoader, RefusesNonFiniteValuesAndIndicesThatDoNotFit) {
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const struct {
    std::string text;
    const char* expect;
  } cases[] = {
      {"v nan 0 -1\nv 1 0 -1\nv 0 1 -1\nf 1 2 3\n", "t.obj:1: vertex x must be finite"},
      {"v 0 inf 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "t.obj:1: vertex y must be finite"},
      {tri + "vn 0 0 nan\nf 1//1 2//1 3//1\n", "normal z must be finite"},
      {tri + "f 1 2 4294967298\n", "t.obj:4: vertex index 4294967298 out of range (3 vertices)"},
      {tri + "f 1 2 99999999999999999999\n", "vertex index '99999999999999999999' is not an integer that fits"},
      {tri + "f 1 2 -5\n", "vertex index -5 out of range (3 vertices)"},
      {tri + "f 1 2 0\n", "vertex index 0 out of range"},
      {tri + "f 1 2\n", "a face needs at least 3 vertices"},
      {tri + "f 1/1 2/1 3/1\n", "texture coordinate index 1 out of range (0 texture coordinates)"},
      {tri + "f 1 2 x\n", "vertex index 'x' is not an integer"},
      {"v 0 0\n", "a vertex needs x y z"},
      {tri, "no faces"},
  };
  for (const auto& c : cases) {
    const std::string e = errorOf([&] { parseObj(c.text, "t.obj"); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.text << " -> '" << e << "'";
  }
  // Relative indices, quads, groups and comments still load.
  const Mesh m = parseObj("# q\no a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\ng b\ns 1\nf -4 -3 -2 -1\n", "q.obj");
  EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
}

TEST(GeoLoader, RefusesNulTokensAndTrailingData) {
  std::string nul = kQuadGeo;
  nul[nul.rfind('1')] = '\0';  // the last st v: "\0" used to parse as 0
  EXPECT_NE(errorOf([&] { parseGeo(nul, "n.geo"); }).find("expected st v (a number), got '?'"), std::string::npos)
      << errorOf([&] { parseGeo(nul, "n.geo"); });
  const std::string lead = std::string(1, '\0') + "1\n4\n0 1 2 3\n";  // "\01" used to be a face count of 0
  EXPECT_NE(errorOf([&] { parseGeo(lead, "n.geo"); }).find("expected face count (an integer), got '?1'"),
            std::string::npos)
      << errorOf([&] { parseGeo(lead, "n.geo"); });
  const std::string e = errorOf([&] { parseGeo(std::string(kQuadGeo) + "0 0 7\n", "t.geo"); });
  EXPECT_NE(e.find("3 tokens after the mesh"), std::string::npos) << e;
}

TEST(SceneJson, RefusesDuplicateKeysAndNulInMeshPaths) {
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const std::string cam = R"("camera": {"eye": [0, 1, 5], "target": [0, 0, 0]})";
  const struct {
    std::string text;
    const char* expect;
  } cases[] = {
      {"{" + cam +
           R"(, "materials": {"m": {}, "m": {"albedo": [1, 0, 0]}}, "meshes": [{"file": "quad.geo", "material": "m"}]})",
       "duplicate key 'm'"},
      {"{" + cam +
           R"(, "materials": {"m": {}}, "meshes": [{"file": "quad.geo", "material": "m", "smooth": true, "smooth": false}]})",
       "duplicate key 'smooth'"},
      {"{" + cam + R"(, "materials": {"m": {}}, "meshes": [{"file": "quad.geo\u0000.geo", "material": "m"}]})",
       "meshes[0].file: contains a NUL character"},
      {"{" + cam +
           R"(, "materials": {"m": {"type": "conductor", "eta": [1, 1, 1]}}, "meshes": [{"file": "quad.geo", "material": "m"}]})",
       "a conductor needs eta and k"},
      {"{" + cam +
           R"(, "materials": {"m": {"type": "conductor", "eta": [1, 1, 1], "k": [1, 0, 1]}}, "meshes": [{"file": "quad.geo", "material": "m"}]})",
       ".k: must be positive"},
  };
  for (const auto& c : cases) {
    const std::string e = errorOf([&] { parseSceneJson(c.text, "s.json", d.string()); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.text << " -> '" << e << "'";
  }
}

// Nesting is bounded before anything recursive walks the document, and the duplicate-key check is
// one linear pass (the callback parser it replaced rescanned the enclosing object at every object's
// end: 10^5 materials took over 120 s); meshes find their material by name in a map.
TEST(SceneJson, DeepNestingIsRefusedAndManyMaterialsResolveByName) {
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const std::string cam = R"("camera": {"eye": [0, 1, 5], "target": [0, 0, 0]})";
  const std::string deep = "{" + cam + R"(, "materials": )" + std::string(100000, '[') + std::string(100000, ']') + "}";
  EXPECT_EQ(errorOf([&] { parseSceneJson(deep, "s.json", d.string()); }), "s.json: nested deeper than 128 levels");
  std::string many = "{" + cam + R"(, "materials": {)";
  for (int k = 0; k < 3000; ++k) many += (k ? ", " : "") + std::string("\"m") + std::to_string(k) + "\": {}";
  many += R"(}, "meshes": [{"file": "quad.geo", "material": "m2777"}, {"file": "quad.geo", "material": "m0"}]})";
  const Scene s = parseSceneJson(many, "s.json", d.string());
  ASSERT_EQ(s.materials.size(), 3000u);
  EXPECT_EQ(s.materials[s.meshes[0].material].name, "m2777");
  EXPECT_EQ(s.materials[s.meshes[1].material].name, "m0");
  // A duplicate among them is still found, however far apart.
  const std::string dup = many.substr(0, many.find("}, \"meshes\"")) + R"(, "m5": {}}, "meshes": [])" + "}";
  EXPECT_EQ(errorOf([&] { parseSceneJson(dup, "s.json", d.string()); }), "s.json: duplicate key 'm5' in an object");
}

TEST(LoadScene, RefusesFoldersAndFifosAsMeshes) {
  const fs::path d = tempDir();
  fs::create_directories(d / "folder.geo");
  fs::remove(d / "fifo.obj");
  ASSERT_EQ(::mkfifo((d / "fifo.obj").c_str(), 0644), 0);
  EXPECT_NE(errorOf([&] { loadScene((d / "folder.geo").string()); }).find("is a folder, not a regular file"),
            std::string::npos)
      << errorOf([&] { loadScene((d / "folder.geo").string()); });
  EXPECT_NE(errorOf([&] { loadScene((d / "fifo.obj").string()); }).find("is a FIFO, not a regular file"),
            std::string::npos);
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

namespace rtb {
namespace {

std::string cameraScene(const std::string& camera, const std::string& mesh = "quad.geo",
                        const std::string& pattern = "") {
  return R"({"camera": )" + camera + R"(, "materials": {"m": {"type": "diffuse")" + pattern +
         R"(}}, "meshes": [{"file": ")" + mesh + R"(", "material": "m"}]})";
}

TEST(SceneJson, AnEyeAboveTheTargetNamesTheUpVector) {
  const fs::path d = tempDir();
  std::ofstream(d / "quad.geo") << kQuadGeo;
  const std::string above = R"({"eye": [0, 5, 0], "target": [0, 0, 0]})";
  const std::string e = errorOf([&] { parseSceneJson(cameraScene(above), "s.json", d.string()); });
  EXPECT_NE(e.find("s.json: camera: the view direction (target - eye = 0, -5, 0) is parallel to up (0, 1, 0)"),
            std::string::npos)
      << e;
  EXPECT_EQ(e.find("not finite"), std::string::npos) << e;
  // With another "up" the same camera loads, and looks down: its forward axis (-z) maps to -y.
  const Scene s =
      parseSceneJson(cameraScene(R"({"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1]})"), "s.json", d.string());
  const glm::vec4 forward = s.camera.cameraToWorld * glm::vec4(0, 0, -1, 0);
  EXPECT_NEAR(forward.y, -1.0f, 1e-6f);
  const std::string zero = errorOf([&] {
    parseSceneJson(cameraScene(R"({"eye": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, 0]})"), "s.json", d.string());
  });
  EXPECT_NE(zero.find("camera.up: must not be zero"), std::string::npos) << zero;
}

TEST(SceneJson, StripesOnAMeshWithoutUvsWarn) {
  const fs::path d = tempDir();
  std::ofstream(d / "tri.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::ofstream(d / "tri_uv.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
  const std::string stripes = R"(, "pattern": {"type": "stripes", "angle": 0, "scale": 4})";
  const std::string cam = R"({"eye": [0, 0, 5], "target": [0, 0, 0]})";
  const Scene flat = parseSceneJson(cameraScene(cam, "tri.obj", stripes), "s.json", d.string());
  ASSERT_EQ(flat.warnings.size(), 1u);
  EXPECT_NE(flat.warnings[0].find("meshes[0] (" + (d / "tri.obj").string() +
                                  "): material 'm' has stripes, but the mesh "
                                  "has no texture coordinates"),
            std::string::npos)
      << flat.warnings[0];
  EXPECT_TRUE(parseSceneJson(cameraScene(cam, "tri_uv.obj", stripes), "s.json", d.string()).warnings.empty());
  EXPECT_TRUE(parseSceneJson(cameraScene(cam, "tri.obj"), "s.json", d.string()).warnings.empty());
}

}  // namespace
}  // namespace rtb
