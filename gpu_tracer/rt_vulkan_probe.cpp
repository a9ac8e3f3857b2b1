// rt-vulkan-probe: the floor of a one-shot rt-vulkan render. Everything such a render cannot skip
// and nothing else: Vulkan instance and device, the scene's acceleration structures, the render's
// own pipeline (same specialization, so the pipeline cache and the driver's caches serve it as they
// serve rt-vulkan), one launch of one pixel at one sample, exit. No image, no statistics.
//   usage: rt-vulkan-probe [--mode auto|query|pipeline] [--scene NAME] [--depth D]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "gpu_tracer/vulkan_engine.h"
#include "rtb/error.h"
#include "rtb/scene_loaders.h"

int main(int argc, char** argv) {
  rtb::EngineOptions o;
  o.mode = "auto";
  std::string scene = "pen-glass";
  int depth = -1;  // the scene's own
  for (int i = 1; i < argc; ++i) {
    if (i + 1 < argc && !std::strcmp(argv[i], "--mode"))
      o.mode = argv[++i];
    else if (i + 1 < argc && !std::strcmp(argv[i], "--scene"))
      scene = argv[++i];
    else if (i + 1 < argc && !std::strcmp(argv[i], "--depth"))
      depth = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "rt-vulkan-probe: unknown argument '%s' (usage: [--mode M] [--scene S] [--depth D])\n",
                   argv[i]);
      return 2;
    }
  }
  try {
    const rtb::Scene s = rtb::makeBuiltinScene(scene);
    const rtb::FlatScene flat = rtb::flatten(s);
    auto engine = rtb::makeVulkanEngine(o);
    engine->build(flat);
    rtb::RenderSettings r = s.settings;
    r.width = r.height = r.spp = 1;
    if (depth >= 0) r.maxDepth = std::uint32_t(depth);
    engine->render(r, {});
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rt-vulkan-probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
