// The behaviour lock: every built-in scene with every engine and mode at 32x24, 2 spp, depths 0, 3
// and 10, both offset modes, plus the unspecialized variant and a min-weight cut-off at depth 10.
// Each render's image hash (FNV-1a over the float bits) and ray counts per kind must equal
// render_lock.txt: a refactor that changes one bit of one image, or one ray, fails here.
//
// The Vulkan lines hold lavapipe's images (CI's device). On another GPU the float rounding differs
// (docs/DESIGN.md §5), so there each Vulkan case must have exactly the naive engine's ray counts
// (its locked line) and an image within kImageTolerance of the naive engine's image at the same
// settings, rendered here; lavapipe passes the same check too.
//
// RTB_RENDER_LOCK_WRITE=FILE writes what this build renders to FILE instead of comparing (for a
// change of the contract itself, reviewed line by line).
#include <algorithm>
#include <cmath>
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
// case of the given engines (an engine that cannot start is skipped with its reason in `skipped`);
// `images`, when given, keeps each case's image under the same key.
std::map<std::string, std::string> renderAll(const std::vector<std::string>& engines, std::string& device,
                                             std::string& skipped, std::map<std::string, Image>* images = nullptr) {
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
            value << hash;
            for (const RayKindInfo& k : kRayKinds) value << ' ' << r.rays.*k.count;
            out[key.str()] = value.str();
            if (images) (*images)[key.str()] = r.image;
          }
      }
  }
  return out;
}

std::map<std::string, std::string> readLock(const std::string& prefix) {
  std::map<std::string, std::string> lock;
  std::ifstream in(RTB_SOURCE_DIR "/bench/lock/render_lock.txt");
  EXPECT_TRUE(in.good()) << "cannot read bench/lock/render_lock.txt";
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

// The built variants of the registry on the CPU (gpu false) or GPU side, each once: a variant that
// picks another at run time ("vulkan") is covered by the ones it picks.
std::vector<std::string> lockedEngines(bool gpu) {
  std::vector<std::string> out;
  for (const EngineInfo& e : knownEngines())
    if (e.built && e.gpu == gpu && !e.variant->picksAnother) out.push_back(e.spec);
  return out;
}

TEST(RenderLock, CpuEnginesRenderTheLockedImagesAndRays) {
  std::vector<std::string> engines = lockedEngines(false);
  engines.push_back("naive:watertight");
  std::string device, skipped;
  const auto got = renderAll(engines, device, skipped);
  EXPECT_EQ(skipped, "");
  checkGroup("cpu ", got, true);
}

// A GPU's image against naive's (docs/DESIGN.md §5 "render lock on other GPUs"): smooth rounding
// differences stay far below kPixelThreshold; a rounding flip (a shadow or secondary ray deciding
// differently on an edge) moves whole samples, so up to kFlipPixels pixels may exceed it.
struct ImageTolerance {
  float pixelThreshold;    // largest channel difference that is rounding, not a flip
  std::size_t flipPixels;  // pixels allowed beyond it, per image
};
constexpr ImageTolerance kImageTolerance{1e-3f, 8};

// Pixels whose largest channel differs by more than the threshold, and the largest difference.
std::pair<std::size_t, float> pixelsOver(const Image& a, const Image& b, float threshold) {
  std::size_t over = 0;
  float worst = 0;
  for (std::size_t p = 0; p < a.rgb.size() / 3; ++p) {
    float d = 0;
    for (int c = 0; c < 3; ++c) d = std::max(d, std::fabs(a.rgb[3 * p + c] - b.rgb[3 * p + c]));
    over += d > threshold;
    worst = std::max(worst, d);
  }
  return {over, worst};
}

// Every Vulkan case against naive: ray counts exactly as locked for naive, images within tolerance.
void checkAgainstNaive(const std::map<std::string, std::string>& got, const std::map<std::string, Image>& images) {
  std::map<std::string, Image> naiveImages;
  std::string device, skipped;
  renderAll({"naive"}, device, skipped, &naiveImages);
  const std::map<std::string, std::string> naiveLock = readLock("cpu ");
  std::size_t worstOver = 0;
  float largest = 0;
  for (const auto& [key, value] : got) {
    // "scene vulkan:mode variant depth offset" -> the same case of naive
    std::istringstream in(key);
    std::string scene, engine, rest;
    in >> scene >> engine;
    std::getline(in, rest);
    const std::string naiveKey = scene + " naive" + rest;
    const auto lock = naiveLock.find(naiveKey);
    ASSERT_NE(lock, naiveLock.end()) << "no naive line for " << key;
    EXPECT_EQ(value.substr(17), lock->second.substr(17)) << key << ": ray counts differ from naive's";
    const Image& a = images.at(key);
    const Image& b = naiveImages.at(naiveKey);
    ASSERT_EQ(a.rgb.size(), b.rgb.size());
    const auto [over, worst] = pixelsOver(a, b, kImageTolerance.pixelThreshold);
    worstOver = std::max(worstOver, over);
    largest = std::max(largest, worst);
    EXPECT_LE(over, kImageTolerance.flipPixels) << key << ": " << over << " pixels differ from naive's by more than "
                                                << kImageTolerance.pixelThreshold << " (largest " << worst << ")";
  }
  std::printf("vulkan against naive: %zu cases, at most %zu pixels over %g in one image, largest difference %g\n",
              got.size(), worstOver, double(kImageTolerance.pixelThreshold), double(largest));
}

TEST(RenderLock, VulkanOnLavapipeRendersTheLockedImagesAndRays) {
  if (!findEngine("vulkan")->built) GTEST_SKIP() << "Vulkan is not in this build";
  std::string device, skipped;
  std::map<std::string, Image> images;
  const auto got = renderAll(lockedEngines(true), device, skipped, &images);
  if (got.empty()) GTEST_SKIP() << "no Vulkan device: " << skipped;
  const bool lavapipe = device.find("llvmpipe") != std::string::npos;
  if (lavapipe) EXPECT_EQ(skipped, "") << "lavapipe runs both modes";
  if (!lavapipe) std::printf("device %s is not lavapipe: hashes printed, not compared\n", device.c_str());
  checkGroup("vulkan ", got, lavapipe);
  checkAgainstNaive(got, images);
}

}  // namespace
}  // namespace rtb::bench
