#include "test/naive_reference.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "naive/naive_intersector.h"
#include "rtb/error.h"
#include "tile_scheduler.h"

#ifndef RTB_REFERENCE_CODE_HASH
#define RTB_REFERENCE_CODE_HASH "unknown"
#endif

namespace rtb {
namespace {

std::string cacheKey(const std::string& spec, const RenderSettings& s, float minWeight) {
  std::ostringstream k;
  k << spec << "|" << s.width << "x" << s.height << "|" << s.spp << "|" << s.maxDepth << "|" << s.bias << "|" << s.seed
    << "|" << int(s.offset) << "|" << minWeight << "|" << RTB_REFERENCE_CODE_HASH;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016zx", std::hash<std::string>{}(k.str()));
  return hex;
}

RenderResult render(const FlatScene& scene, const RenderSettings& s, float minWeight) {
  const NaiveIntersector<float> isect(scene);
  const WhittedIntegrator<float, NaiveIntersector<float>> integrator(scene, isect, s, minWeight);
  RenderResult r;
  r.engine = "naive";
  const std::uint32_t threads = std::max(1u, std::thread::hardware_concurrency());
  r.samplesDone = renderTiles<float>(s, TileGrid::rows(s), threads, {}, r, integratorTiles(integrator, nullptr));
  return r;
}

}  // namespace

RenderResult naiveReference(const FlatScene& scene, const RenderSettings& s, float minWeight, const std::string& spec) {
  const char* dir = std::getenv("RTB_TEST_CACHE");
  if (spec.empty() || !dir || !*dir) return render(scene, s, minWeight);
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  const std::string base = (fs::path(dir) / ("naive-" + cacheKey(spec, s, minWeight))).string();
  if (fs::exists(base + ".rays") && fs::exists(base + ".pfm")) {
    RenderResult r;
    r.engine = "naive";
    std::ifstream f(base + ".rays");
    for (const RayKindInfo& k : kRayKinds) f >> r.rays.*k.count;
    if (f) {
      r.image = readImage(base + ".pfm");
      if (r.image.width == s.width && r.image.height == s.height) return r;
    }
  }
  RenderResult r = render(scene, s, minWeight);
  writeImage(r.image, base + ".pfm");  // image first: the counts file marks the entry complete
  std::ostringstream rays;
  for (const RayKindInfo& k : kRayKinds) rays << r.rays.*k.count << (k.kind == RayKind::Shadow ? "\n" : " ");
  writeFileAtomic(base + ".rays", rays.str());
  return r;
}

}  // namespace rtb
