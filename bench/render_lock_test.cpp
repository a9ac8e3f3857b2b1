// The behaviour lock: every built-in scene with every engine and mode at 32x24, 2 spp, depths 0, 3
// and 10, both offset modes, plus the unspecialized variant and a min-weight cut-off at depth 10.
// Each render's image hash (FNV-1a over the float bits) and ray counts per kind must equal
// render_lock.txt: a refactor that changes one bit of one image, or one ray, fails here.
//
// The Vulkan lines hold lavapipe's images (CI's device). On another GPU the float rounding differs
// (docs/DESIGN.md §5), so there the Vulkan cases are printed, not compared.
//
// RTB_RENDER_LOCK_WRITE=FILE writes what this build renders to FILE instead of comparing (for a
// change of the contract itself, reviewed line by line).
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rtb/error.h"
#include "rtb/scene_loaders.h"
#include "rtbench_engines.h"

namespace rtb::bench {
namespace {

std::uint64_t imageHash(const Image& img) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64 (offset basis, prime 1099511628211)
  auto add = [&](const void* data, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  add(&img.width, sizeof img.width);
  add(&img.height, sizeof img.height);
  add(img.rgb.data(), img.rgb.size() * sizeof(float));
  return h;
}

struct Variant {
  const char* name;
  bool specialize;
  float minWeight;
  std::vector<std::uint32_t> depths;
  std::vector<OffsetMode> offsets;
};

const std::vector<Variant>& variants() {
  static const std::vector<Variant> kVariants = {
      {"default", true, 0.0f, {0, 3, 10}, {OffsetMode::Bias, OffsetMode::Robust}},
      {"unspecialized", false, 0.0f, {10}, {OffsetMode::Bias}},
      {"min-weight-0.05", true, 0.05f, {10}, {OffsetMode::Bias, OffsetMode::Robust}},
  };
  return kVariants;
}

// spec as rtbench names it, plus "naive:watertight".
std::unique_ptr<Engine> makeEngine(const std::string& spec, const Variant& v) {
  EngineOptions o;
  o.threads = 2;
  o.specialize = v.specialize;
  o.minWeight = v.minWeight;
  if (spec != "naive:watertight") return createEngine(spec, o);
  o.watertight = true;
  return createEngine("naive", o);
}

// "scene engine variant depth offset" -> "hash primary reflection refraction shadow", for every
// case of the given engines (an engine that cannot start is skipped with its reason in `skipped`).
std::map<std::string, std::string> renderAll(const std::vector<std::string>& engines, std::string& device,
                                             std::string& skipped) {
  std::map<std::string, std::string> out;
  for (const BuiltinSceneInfo& info : builtinScenes()) {
    const FlatScene scene = flatten(makeBuiltinScene(info.name));
    for (const std::string& spec : engines)
      for (const Variant& v : variants()) {
        std::unique_ptr<Engine> engine;
        try {
          engine = makeEngine(spec, v);
        } catch (const Error& e) {
          skipped += spec + ": " + e.what() + "\n";
          continue;
        }
        engine->build(scene);
        for (std::uint32_t depth : v.depths)
          for (OffsetMode offset : v.offsets) {
            RenderSettings s;
            s.width = 32, s.height = 24, s.spp = 2, s.maxDepth = depth, s.offset = offset;
            const RenderResult r = engine->render(s, {});
            device = r.device;
            std::ostringstream key, value;
            key << info.name << ' ' << spec << ' ' << v.name << ' ' << depth << ' '
                << (offset == OffsetMode::Robust ? "robust" : "bias");
            char hash[17];
            std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(imageHash(r.image)));
            value << hash << ' ' << r.rays.primary << ' ' << r.rays.reflection << ' ' << r.rays.refraction << ' '
                  << r.rays.shadow;
            out[key.str()] = value.str();
          }
      }
  }
  return out;
}

std::map<std::string, std::string> readLock(const std::string& prefix) {
  std::map<std::string, std::string> lock;
  std::ifstream in(RTB_SOURCE_DIR "/bench/render_lock.txt");
  EXPECT_TRUE(in.good()) << "cannot read bench/render_lock.txt";
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#' || line.rfind(prefix, 0) != 0) continue;
    const std::size_t bar = line.find(" : ");
    lock[line.substr(prefix.size(), bar - prefix.size())] = line.substr(bar + 3);
  }
  return lock;
}

// Compares (or, with RTB_RENDER_LOCK_WRITE, appends) one group's lines, each prefixed `prefix`.
void checkGroup(const std::string& prefix, const std::map<std::string, std::string>& got, bool compare) {
  if (const char* path = std::getenv("RTB_RENDER_LOCK_WRITE")) {
    std::ofstream out(path, std::ios::app);
    for (const auto& [k, v] : got) out << prefix << k << " : " << v << '\n';
    std::printf("wrote %zu lines of group '%s' to %s\n", got.size(), prefix.c_str(), path);
    return;
  }
  const std::map<std::string, std::string> lock = readLock(prefix);
  std::size_t differ = 0;
  for (const auto& [k, want] : lock) {
    const auto it = got.find(k);
    if (it == got.end()) {
      ADD_FAILURE() << "not rendered: " << prefix << k;
      continue;
    }
    if (it->second == want) continue;
    ++differ;
    if (compare) ADD_FAILURE() << prefix << k << "\n  locked:   " << want << "\n  rendered: " << it->second;
  }
  for (const auto& [k, v] : got)
    if (!lock.count(k)) ADD_FAILURE() << "rendered but not in render_lock.txt: " << prefix << k << " : " << v;
  std::printf("%s%zu cases, %zu differ from render_lock.txt\n", prefix.c_str(), lock.size(), differ);
}

TEST(RenderLock, CpuEnginesRenderTheLockedImagesAndRays) {
  std::vector<std::string> engines = {"naive", "naive-double", "naive:watertight"};
  if (findEngine("embree")->built)
    for (const char* e : {"embree", "embree:single", "embree:wavefront"}) engines.push_back(e);
  std::string device, skipped;
  const auto got = renderAll(engines, device, skipped);
  EXPECT_EQ(skipped, "");
  checkGroup("cpu ", got, true);
}

TEST(RenderLock, VulkanOnLavapipeRendersTheLockedImagesAndRays) {
  if (!findEngine("vulkan")->built) GTEST_SKIP() << "Vulkan is not in this build";
  std::string device, skipped;
  const auto got = renderAll({"vulkan:query", "vulkan:pipeline"}, device, skipped);
  if (got.empty()) GTEST_SKIP() << "no Vulkan device: " << skipped;
  EXPECT_EQ(skipped, "") << "lavapipe runs both modes";
  const bool lavapipe = device.find("llvmpipe") != std::string::npos;
  if (!lavapipe) std::printf("device %s is not lavapipe: cases are printed, not compared\n", device.c_str());
  checkGroup("vulkan ", got, lavapipe);
}

}  // namespace
}  // namespace rtb::bench
