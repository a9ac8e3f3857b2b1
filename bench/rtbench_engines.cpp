#include "rtbench_engines.h"

#include <algorithm>
#include <map>
#include <memory>

#include "naive/naive_engine.h"
#include "rtb/error.h"

#ifdef RTBENCH_HAVE_EMBREE
#include <embree3/rtcore_config.h>

#include "embree/embree_engine.h"
#endif
#ifdef RTBENCH_HAVE_VULKAN
#if __has_include("vulkan_engine.h")
#include "vulkan_engine.h"
#else
#include "gpu_tracer/vulkan_engine.h"
#endif
#endif
#ifdef RTBENCH_HAVE_OIIO
#include <OpenImageIO/oiioversion.h>
#endif

#include <benchmark/benchmark.h>
#include <glm/detail/setup.hpp>

namespace rtb::bench {

const std::vector<EngineInfo>& knownEngines() {
#ifdef RTBENCH_HAVE_EMBREE
  constexpr bool kEmbree = true;
#else
  constexpr bool kEmbree = false;
#endif
#ifdef RTBENCH_HAVE_VULKAN
  constexpr bool kVulkan = true;
#else
  constexpr bool kVulkan = false;
#endif
  const std::string noEmbree = kEmbree ? "" : "not in this build (configure with -DRTB_WITH_EMBREE=ON)";
  const std::string noVulkan = kVulkan ? "" : "not in this build (configure with -DRTB_WITH_VULKAN=ON)";
  static const std::vector<EngineInfo> kEngines = {
      {"naive", true, "", false, false},
      {"naive-double", true, "", false, false},
      {"embree", kEmbree, noEmbree, true, false},
      {"embree:single", kEmbree, noEmbree, true, false},
      {"embree:wavefront", kEmbree, noEmbree, true, false},
      {"vulkan", kVulkan, noVulkan, false, true},
      {"vulkan:query", kVulkan, noVulkan, false, true},
      {"vulkan:pipeline", kVulkan, noVulkan, false, true},
  };
  return kEngines;
}

const EngineInfo* findEngine(const std::string& spec) {
  for (const EngineInfo& e : knownEngines())
    if (e.spec == spec) return &e;
  return nullptr;
}

std::vector<std::string> expandEngineSpec(const std::string& spec) {
  if (spec == "all") {
    std::vector<std::string> out;
    for (const char* name : {"naive", "embree", "vulkan"})
      if (findEngine(name)->built) out.push_back(name);
    return out;
  }
  if (!findEngine(spec)) {
    std::string names;
    for (const EngineInfo& e : knownEngines()) names += (names.empty() ? "" : ", ") + e.spec;
    throw Error("--engines: unknown engine '" + spec + "' (expected all, " + names + ")");
  }
  return {spec};
}

std::uint32_t normalizeThreads(const std::string& spec, std::uint32_t threads) {
  const EngineInfo* e = findEngine(spec);
  if (e && e->gpu) return 0;
  if (e && !e->usesThreads) return 1;
  return threads;
}

std::unique_ptr<Engine> createEngine(const std::string& spec, EngineOptions o) {
  const EngineInfo* info = findEngine(spec);
  if (!info) throw Error("unknown engine '" + spec + "'");
  if (!info->built) throw Error(spec + ": " + info->note);
  if (spec == "naive" || spec == "naive-double") {
    o.doublePrecision = spec == "naive-double";
    return makeNaiveEngine(o);
  }
#ifdef RTBENCH_HAVE_EMBREE
  if (spec.rfind("embree", 0) == 0) {  // embree is its packet path, embree:single its single rays
    o.trace = spec == "embree" ? "packet" : spec.substr(spec.find(':') + 1);
    return makeEmbreeEngine(o);
  }
#endif
#ifdef RTBENCH_HAVE_VULKAN
  if (spec.rfind("vulkan", 0) == 0) {
    o.mode = spec == "vulkan" ? "auto" : spec.substr(spec.find(':') + 1);
    return makeVulkanEngine(o);
  }
#endif
  RTB_CHECK(false && "engine marked built without a factory");
  return nullptr;
}

std::unique_ptr<Engine> createEngine(const std::string& spec, std::uint32_t threads, bool countRays, float minWeight) {
  EngineOptions o;
  o.threads = threads;
  o.countRays = countRays;
  o.minWeight = minWeight;
  return createEngine(spec, o);
}

std::function<std::vector<std::string>(const std::string& spec)> usableEngines(
    std::vector<std::pair<std::string, std::string>>& notes) {
  auto usable = std::make_shared<std::map<std::string, bool>>();
  return [&notes, usable](const std::string& spec) {
    std::vector<std::string> out;
    for (const std::string& e : expandEngineSpec(spec)) {
      const EngineInfo* info = findEngine(e);
      if (!info->built) {
        const std::pair<std::string, std::string> note{e, "skipped, " + info->note};
        if (std::find(notes.begin(), notes.end(), note) == notes.end()) notes.push_back(note);
        continue;
      }
      if (info->gpu) {
        // A build with Vulkan on a machine without a ray-tracing device: skipped with the reason.
        if (!usable->count(e)) {
          try {
            createEngine(e, 0, true);
            (*usable)[e] = true;
          } catch (const Error& err) {
            (*usable)[e] = false;
            notes.push_back({e, std::string("skipped, no usable device (") + err.what() + ")"});
          }
        }
        if (!(*usable)[e]) continue;
      }
      out.push_back(e);
    }
    return out;
  };
}

std::vector<std::pair<std::string, std::string>> libraryVersions() {
  std::vector<std::pair<std::string, std::string>> v;
#ifdef RTBENCH_BENCHMARK_VERSION
  v.emplace_back("google_benchmark", RTBENCH_BENCHMARK_VERSION);
#endif
#ifdef RTBENCH_HAVE_EMBREE
  v.emplace_back("embree", RTC_VERSION_STRING);
#endif
#ifdef RTBENCH_HAVE_OIIO
  v.emplace_back("openimageio", OIIO_VERSION_STRING);
#endif
#ifdef RTBENCH_GLSLANG_VERSION
  v.emplace_back("glslang", RTBENCH_GLSLANG_VERSION);
#endif
#ifdef RTBENCH_VULKAN_VERSION
  v.emplace_back("vulkan_headers", RTBENCH_VULKAN_VERSION);
#endif
  v.emplace_back("glm", std::to_string(GLM_VERSION_MAJOR) + "." + std::to_string(GLM_VERSION_MINOR) + "." +
                            std::to_string(GLM_VERSION_PATCH) + "." + std::to_string(GLM_VERSION_REVISION));
  return v;
}

}  // namespace rtb::bench
