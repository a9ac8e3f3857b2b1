// The measured scene and its manifest: directly, without rtbench.
#include "rtbench_scene.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "rtb/error.h"
#include "rtbench_manifest.h"

namespace rtb::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(RtbenchScene, OneEnginePerConfigurationBuiltOnceAndDroppedWithTheScene) {
  MeasuredScene scene;
  EXPECT_FALSE(scene.holds("mirror-box"));
  scene.load("mirror-box");
  EXPECT_TRUE(scene.holds("mirror-box"));
  EXPECT_FALSE(scene.holds("pen-glass"));
  EXPECT_GT(scene.features().triangles, 0u);
  Engine& a = scene.engine("naive", 1);
  EXPECT_EQ(&scene.engine("naive", 1), &a);
  EXPECT_NE(&scene.engine("naive", 1, 1e-5f), &a);
  RenderSettings s;
  s.width = 8, s.height = 6, s.maxDepth = 2;
  EXPECT_GT(a.render(s, {}).rays.primary, 0u) << "engines are created counting rays";
  scene.load("pen-glass");
  EXPECT_TRUE(scene.holds("pen-glass"));
  EXPECT_FALSE(scene.holds("mirror-box"));
}

TEST(RtbenchScene, ASceneThatDoesNotLoadIsAnErrorAndHoldsNothing) {
  MeasuredScene scene;
  EXPECT_THROW(scene.load("/nonexistent/scene.json"), Error);
  EXPECT_FALSE(scene.holds("/nonexistent/scene.json"));
}

fs::path manifestFile(const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("rtbench_manifest_" + std::to_string(::getpid()) + ".json");
  std::ofstream(p) << text;
  return p;
}

TEST(RtbenchManifest, AbsentIsEmptyAndWrongShapesAreOneLineNamingTheField) {
  EXPECT_EQ(readManifest("/nonexistent/manifest.json"), json::object());
  const std::pair<const char*, const char*> bad[] = {{"[1]", "expected a JSON object"},
                                                     {"{\"runs\": {}}", "\"runs\" should be a list"},
                                                     {"{\"engines\": []}", "\"engines\" should be an object"},
                                                     {"{\"references\": {\"h\": 3}}", "entry h should be an object"},
                                                     {"{", "not valid JSON"}};
  for (const auto& [text, says] : bad) {
    const fs::path p = manifestFile(text);
    try {
      readManifest(p.string());
      ADD_FAILURE() << text << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << text << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
    fs::remove(p);
  }
  const fs::path p = manifestFile("{\"runs\": [{\"commit\": \"a\"}], \"host\": {\"os\": 1}}");
  EXPECT_EQ(readManifest(p.string())["runs"].size(), 1u);
  fs::remove(p);
}

TEST(RtbenchManifest, StampingKeepsTheRunsAndRecordsThisBuildAndItsNotes) {
  json m = {{"runs", json::array({json::object({{"commit", "old"}})})}, {"git_commit", "old"}, {"created", "then"}};
  stampManifest(m, "c1", "v1", "m1", {{"vulkan", "skipped, no usable device"}});
  EXPECT_EQ(m["runs"].size(), 1u);
  EXPECT_EQ(m["build"]["commit"], "c1");
  EXPECT_EQ(m["build"]["code_version"], "v1");
  EXPECT_EQ(m["machine"], "m1");
  EXPECT_EQ(m["created"], "then");
  EXPECT_FALSE(m.contains("git_commit"));
  EXPECT_EQ(m["engines"]["vulkan"]["note"], "skipped, no usable device");
  EXPECT_TRUE(m["engines"]["naive"]["built"].get<bool>());
  for (const char* k : {"references", "scenes", "host"}) EXPECT_TRUE(m[k].is_object()) << k;
}

}  // namespace
}  // namespace rtb::bench
